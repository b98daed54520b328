/* The sampled plant: omnimav_fmu.sampled.SampledPlant in C (see kernels.h). At doStep(t, h) the
 * inputs as commanded are held over [t, t + h], negative thrusts clamped at 0 and counted, and the
 * state is advanced by `rk4_advance` with ceil(h / max_step) equal RK4 sub-steps. */
#include <math.h>
#include <stdio.h>
#include <string.h>

int plant_setup(PlantModel *m, const double scalars[N_SCALARS], double max_step, char *message, size_t size)
{
    char text[32];
    if (vehicle_params_check(scalars, message, size)) return -1;
    if (!(isfinite(max_step) && max_step > 0.0)) {
        format_repr(max_step, text, sizeof text);
        snprintf(message, size, "parameter max_step must be finite and > 0, got %s", text);
        return -1;
    }
    vehicle_params_vector(scalars, m->p);
    m->max_step = max_step;
    return 0;
}

unsigned plant_clamp(const double command[NU], double u[NU])
{
    unsigned negative = 0;
    memcpy(u, command, NU * sizeof *u);
    for (int i = 0; i < N_LINKS; ++i)
        if (u[i] < 0.0) {
            u[i] = 0.0;
            negative |= 1u << i;
        }
    return negative;
}

void plant_count_clamps(PlantState *s, const double command[NU], double t, char *warning, size_t size)
{
    double u[NU];
    unsigned negative = plant_clamp(command, u);
    char ts[32], value[32];
    warning[0] = '\0';
    for (int i = 0; i < N_LINKS; ++i) {
        unsigned bit = 1u << i;
        if ((negative & bit) && !(s->clamped & bit)) {
            format_repr(command[i], value, sizeof value);
            format_repr(t, ts, sizeof ts);
            append_text(warning, size, "%sinput %s = %s N < 0 at t = %s s: clamped to 0 (a propeller pushes one way; "
                        "counted in clamp_count)", warning[0] ? "\n" : "", INPUT_NAMES[i], value, ts);
        }
        s->clamp_count += (negative & bit) != 0;
    }
    s->clamped = negative;
}

/* The names of the states ("vx, omega"), or of their derivatives ("der(vx), der(omega)"), whose
 * values[0..NX) are not finite; 0 when all are finite. */
static int non_finite_names(const double values[NX], int derivatives, char *names, size_t size)
{
    names[0] = '\0';
    for (int i = 0; i < NX; ++i)
        if (!isfinite(values[i]))
            append_text(names, size, derivatives ? "%sder(%s)" : "%s%s", names[0] ? ", " : "", STATE_NAMES[i]);
    return names[0] != '\0';
}

/* Sub-steps of a step h (integrate.substeps); -1 with the message when too many. */
static int substeps(double t, double h, double max_step, char *error, size_t size)
{
    double n = fmax(1.0, ceil(h / max_step - SUBSTEP_TOLERANCE));
    if (n > MAX_SUBSTEPS) {
        char ts[32], hs[32], ms[32];
        format_repr(t, ts, sizeof ts);
        format_repr(h, hs, sizeof hs);
        format_repr(max_step, ms, sizeof ms);
        snprintf(error, size, "doStep(%s, %s) failed: a step h = %s s with max_step = %s s needs %.0f RK4 sub-steps; "
                 "at most %d are allowed (raise max_step or shorten the step)", ts, hs, hs, ms, n, MAX_SUBSTEPS);
        return -1;
    }
    return (int)n;
}

int plant_step(const PlantModel *m, PlantState *s, const double command[NU], const double d[3], double t, double h,
               char *warning, char *error, size_t size)
{
    double u[NU], x[NX];
    char ts[32], hs[32], bad[256];
    int n, failed;
    error[0] = '\0';
    plant_count_clamps(s, command, t, warning, size);
    plant_clamp(command, u);
    n = substeps(t, h, m->max_step, error, size);
    if (n < 0) return -1;
    failed = rk4_advance(s->x, u, d, h, n, m->p, x) != 0;
    if (!failed && !non_finite_names(x, 0, bad, sizeof bad)) {
        memcpy(s->x, x, sizeof x);
        return 0;
    }
    format_repr(t, ts, sizeof ts);
    format_repr(h, hs, sizeof hs);
    if (failed) snprintf(error, size, "doStep(%s, %s) failed: %s", ts, hs, KERNEL_FAILURE);
    else snprintf(error, size, "state %s became non-finite in doStep(%s, %s); state kept at t = %s", bad, ts, hs, ts);
    return -1;
}

int plant_derivatives(const double p[N_P], const double x[NX], const double command[NU], const double d[3], double t,
                      double dx[NX], char *error, size_t size)
{
    double u[NU];
    char ts[32], bad[256];
    error[0] = '\0';
    plant_clamp(command, u);
    memcpy(dx, x + NQ, NQ * sizeof *dx);
    format_repr(t, ts, sizeof ts);
    if (accelerations(x, x + NQ, u, d, p, dx + NQ) != 0) {
        snprintf(error, size, "the state derivatives at t = %s are not defined: %s", ts, KERNEL_FAILURE);
        return -1;
    }
    if (non_finite_names(dx, 1, bad, sizeof bad)) {
        snprintf(error, size, "state derivative %s is not finite at t = %s (the motion diverged)", bad, ts);
        return -1;
    }
    return 0;
}
