/* Controller model of the native controller FMUs: an adapter over the kernels' sampled controller
 * (kernels.h, omnimav_fmu/kernels/c/controller.c and law.c), the code the PythonFMU controller
 * runs too.
 *
 * At doStep(t, h) the controller uses its inputs as set (plant state and reference at t),
 * computes w = (v_1, v_2, u_Nd | tau_a) and advances its compensator state z over h with w held.
 * f[1] = z_1 and u_Ns = z_2 are state outputs; the third output, condition and singular are
 * algebraic: the law at the inputs now set and the current z, evaluated once per change (the
 * kernels' cache, cleared when core.dirty says an input changed). The controller state is model
 * data, so part of the FMU state.
 *
 * Relies on the table order of fmu_src.pythonfmu.controller.controller_variables (checked by the build):
 * scalars from VR_m_b, poles from VR_pole_1, plant state from VR_x, reference from VR_x_ref. */
#include <string.h>

#include "slave.h"

#if OPTION == 2
#define VR_THIRD VR_u_Nd
#else
#define VR_THIRD VR_tau_a
#endif

typedef struct {
    ControlLaw law;
    ControllerState state;
    int built;  /* law and state are set (after a successful initialisation) */
} ControllerData;

size_t model_data_size(void) { return sizeof(ControllerData); }

/* The law from the parameters as set; 0, or -1 with the reason in message. */
static int setup(const Slave *s, ControlLaw *law, char *message, size_t size)
{
    const double *v = s->core.values;
    return law_setup(law, v + VR_m_b, v + VR_pole_1, v[VR_integral_action] != 0.0, v[VR_integral_pole], message, size);
}

int model_initialize(Slave *s)
{
    ControllerData *m = s->model;
    const double *v = s->core.values;
    char message[MESSAGE_SIZE];
    if (setup(s, &m->law, message, sizeof message)) {
        slave_error(s, "invalid parameter: %s", message);
        return -1;
    }
    /* a bumpless start: z consistent with the plant state and reference set during initialisation */
    if (controller_start(&m->law, &m->state, v + VR_x, v + VR_x_ref, message, sizeof message)) {
        slave_error(s, "%s", message);
        return -1;
    }
    m->built = 1;
    return 0;
}

int model_outputs(Slave *s, const ValueReference vr[], size_t nvr)
{
    ControllerData *m = s->model;
    double *v = s->core.values;
    ControlLaw provisional_law; /* before initialisation: the law of the parameters as set, from hover */
    ControllerState provisional_state;
    const ControlLaw *law = &m->law;
    ControllerState *state = &m->state;
    char warning[MESSAGE_SIZE], error[MESSAGE_SIZE];
    int algebraic = 0;
    if (!m->built) {
        if (setup(s, &provisional_law, error, sizeof error)) {
            slave_error(s, "cannot compute the outputs: invalid parameter: %s", error);
            return -1;
        }
        law = &provisional_law;
        state = &provisional_state;
        controller_reset(law, state);
    }
    v[VR_f_1] = state->z[0];
    v[VR_u_Ns] = state->z[1];
    for (size_t i = 0; i < nvr; ++i) algebraic |= vr[i] == VR_THIRD || vr[i] == VR_condition || vr[i] == VR_singular;
    if (!algebraic) return 0;
    if (s->core.dirty) state->current = 0;
    s->core.dirty = 0;
    int status = controller_evaluate(law, state, v + VR_x, v + VR_x_ref, s->core.time, warning, error, sizeof error);
    if (warning[0]) slave_warning(s, "%s", warning);
    if (status) {
        slave_error(s, "cannot compute the outputs: %s", error);
        return -1;
    }
    v[VR_THIRD] = state->out.u[2];
    v[VR_condition] = state->out.condition;
    v[VR_singular] = state->out.singular;
    return 0;
}

int model_step(Slave *s, double t, double h)
{
    ControllerData *m = s->model;
    const double *v = s->core.values;
    char warning[MESSAGE_SIZE], error[MESSAGE_SIZE];
    if (s->core.dirty) m->state.current = 0;
    s->core.dirty = 0;
    int status = controller_step(&m->law, &m->state, v + VR_x, v + VR_x_ref, t, h, warning, error, sizeof error);
    if (warning[0]) slave_warning(s, "%s", warning);
    if (status) slave_error(s, "%s", error);
    return status;
}
