/* Plant model of the native plant FMUs: an adapter over the kernels' sampled plant (kernels.h,
 * omnimav_fmu/kernels/c/plant.c), the code the PythonFMU plant runs too.
 *
 * Outputs are the state x = (q, q') and clamp_count; they depend on no input. At doStep(t, h)
 * the inputs as set are held over [t, t + h] (negative thrusts clamped at 0 and counted) and the
 * state is advanced with ceil(h / max_step) equal RK4 sub-steps.
 *
 * Model Exchange: the continuous states are x; their derivatives (q', q'') come from the same
 * kernels (plant_derivatives: the right-hand side the RK4 integrates) at the inputs as set, with
 * negative thrusts clamped at 0 as in doStep. clamp_count then counts the (completed integrator
 * step, thrust input) pairs whose thrust is negative when the step completes.
 *
 * Relies on the table order of fmu_src.build.native.NativeSpec.variables (checked by the
 * build): the scalar parameters from VR_m_b, the start values from VR_x0, the inputs from
 * VR_f_1, the disturbances from VR_d_x, the state outputs from VR_x and the state
 * derivatives from VR_der_x, each in state or kernel order. */
#include <math.h>
#include <string.h>

#include "slave.h"

typedef struct {
    PlantModel model;
    PlantState state;
    int built;
} PlantData;

size_t model_data_size(void) { return sizeof(PlantData); }

/* Log each line of a kernel warning. */
static void log_warnings(Slave *s, char *warning)
{
    for (char *line = strtok(warning, "\n"); line; line = strtok(NULL, "\n")) slave_warning(s, "%s", line);
}

int model_initialize(Slave *s)
{
    PlantData *m = s->model;
    const double *v = s->core.values;
    char message[MESSAGE_SIZE];
    if (plant_setup(&m->model, v + VR_m_b, v[VR_max_step], message, sizeof message)) {
        slave_error(s, "invalid parameter: %s", message);
        return -1;
    }
    memcpy(m->state.x, v + VR_x0, sizeof m->state.x);
    m->built = 1;
    return 0;
}

/* The state now: x once initialised, before that the start values. */
static const double *state_now(Slave *s)
{
    PlantData *m = s->model;
    return m->built ? m->state.x : s->core.values + VR_x0;
}

int model_derivatives(Slave *s, double dx[])
{
    PlantData *m = s->model;
    const double *v = s->core.values;
    char message[MESSAGE_SIZE];
    double provisional[N_P]; /* before initialisation: the parameters as set */
    const double *p = m->model.p;
    if (!m->built) {
        if (vehicle_params_check(v + VR_m_b, message, sizeof message)) {
            slave_error(s, "cannot compute the state derivatives: invalid parameter: %s", message);
            return -1;
        }
        vehicle_params_vector(v + VR_m_b, provisional);
        p = provisional;
    }
    if (plant_derivatives(p, state_now(s), v + VR_f_1, v + VR_d_x, s->core.time, dx, message, sizeof message)) {
        slave_error(s, "%s", message);
        return -1;
    }
    return 0;
}

int model_outputs(Slave *s, const ValueReference vr[], size_t nvr)
{
    PlantData *m = s->model;
    double *v = s->core.values;
    memcpy(v + VR_x, state_now(s), NX * sizeof *v);
    v[VR_clamp_count] = m->state.clamp_count;
    for (size_t i = 0; i < nvr; ++i)
        if (vr[i] >= VR_der_x && vr[i] < VR_der_x + NX) return model_derivatives(s, v + VR_der_x);
    return 0;
}

void model_states(Slave *s, double x[])
{
    memcpy(x, state_now(s), NX * sizeof *x);
}

int model_set_states(Slave *s, const double x[])
{
    PlantData *m = s->model;
    for (int i = 0; i < NX; ++i)
        if (!isfinite(x[i])) {
            char value[32];
            format_repr(x[i], value, sizeof value);
            slave_error(s, "continuous state %s = %s is not finite; keeping the states", VAR_NAME[VR_x + i], value);
            return -1;
        }
    memcpy(m->state.x, x, sizeof m->state.x);
    return 0;
}

void model_completed_step(Slave *s)
{
    PlantData *m = s->model;
    char warning[MESSAGE_SIZE];
    plant_count_clamps(&m->state, s->core.values + VR_f_1, s->core.time, warning, sizeof warning);
    log_warnings(s, warning);
}

int model_step(Slave *s, double t, double h)
{
    PlantData *m = s->model;
    const double *v = s->core.values;
    char warning[MESSAGE_SIZE], error[MESSAGE_SIZE];
    int status = plant_step(&m->model, &m->state, v + VR_f_1, v + VR_d_x, t, h, warning, error, sizeof error);
    log_warnings(s, warning);
    if (status) slave_error(s, "%s", error);
    return status;
}
