/* The sampled controller: omnimav_fmu.sampled.SampledController in C (see kernels.h), over the
 * law of law.c. At doStep(t, h) it uses its inputs as set (plant state and reference at t),
 * computes w = (v_1, v_2, u_Nd | tau_a) and advances its compensator state z = (u_1, u_Ns, u_1',
 * u_Ns') over h with w held. The law at the inputs now set and z is evaluated once per change
 * (s->current). With integral action sigma starts bumpless and advances with z (frozen while the
 * law is singular or a thrust command is negative). */
#if EXTENDED
#include <math.h>
#include <stdio.h>
#include <string.h>

void controller_reset(const ControlLaw *law, ControllerState *s)
{
    memset(s, 0, sizeof *s);
    memcpy(s->z, law->hover_z, sizeof s->z);
}

int controller_start(const ControlLaw *law, ControllerState *s, const double x[NX], const double ref[15], char *error,
                     size_t size)
{
    controller_reset(law, s);
    error[0] = '\0';
    if (law_consistent_state(law, x, ref, s->z) ||
        (law->integral_action && law_consistent_integral(law, x, s->z, ref, s->integral))) {
        snprintf(error, size, "%s", START_FAILURE);
        return -1;
    }
    s->started = 1;
    return 0;
}

int controller_evaluate(const ControlLaw *law, ControllerState *s, const double x[NX], const double ref[15], double t,
                        char *warning, char *error, size_t size)
{
    char ts[32];
    warning[0] = error[0] = '\0';
    if (s->current) return 0;
    if (law_evaluate(law, x, s->z, ref, s->has_previous ? s->previous : NULL, s->integral, &s->out)) {
        snprintf(error, size, "%s", s->out.message);
        return -1;
    }
    if (s->out.singular && !s->was_singular) {
        /* reported when first computed, so a master that reads `singular` can quote it */
        format_repr(t, ts, sizeof ts);
        snprintf(warning, size, "singular configuration at t = %s s: %s", ts, s->out.message);
        s->was_singular = 1;
    }
    s->current = 1;
    return 0;
}

int controller_step(const ControlLaw *law, ControllerState *s, const double x[NX], const double ref[15], double t,
                    double h, char *warning, char *error, size_t size)
{
    char ts[32], hs[32], w[3][32];
    double z[4], integral[3];
    if (controller_evaluate(law, s, x, ref, t, warning, error, size)) {
        char reason[MESSAGE_SIZE];
        format_repr(t, ts, sizeof ts);
        format_repr(h, hs, sizeof hs);
        snprintf(reason, sizeof reason, "%s", error);
        snprintf(error, size, "doStep(%s, %s) failed: %s", ts, hs, reason);
        return -1;
    }
    s->was_singular = s->out.singular;
    memcpy(s->previous, s->out.side, sizeof s->previous);
    s->has_previous = 1;
    if (!(isfinite(s->out.w[0]) && isfinite(s->out.w[1]) && isfinite(s->out.w[2]))) {
        format_repr(t, ts, sizeof ts);
        for (int i = 0; i < 3; ++i) format_repr(s->out.w[i], w[i], sizeof w[i]);
        snprintf(error, size, "control law gave non-finite w = [%s, %s, %s] at t = %s s", w[0], w[1], w[2], ts);
        return -1;
    }
    law_advance(s->z, s->out.w, h, z);
    memcpy(s->z, z, sizeof z);
    if (law->integral_action) {
        law_advance_integral(s->integral, &s->out, h, integral);
        memcpy(s->integral, integral, sizeof integral);
    }
    s->current = 0;
    return 0;
}
#endif
