/* Reference model of the native reference FMU: an adapter over the kernels' reference (kernels.h,
 * omnimav_fmu/kernels/c/reference.c), the code the PythonFMU reference runs too.
 *
 * Outputs depend on time only: after doStep(t, h) they are the reference at t + h (before the
 * first step, at the start time). The parameters from VR_mode are Reference's fields in order,
 * the outputs from VR_x_ref those of omnimav_fmu.names.reference_names (checked by the build). */
#include <math.h>

#include "slave.h"

typedef struct {
    int valid;  /* the outputs hold the reference at time `at` */
    double at;
} ReferenceData;

size_t model_data_size(void) { return sizeof(ReferenceData); }

int model_initialize(Slave *s)
{
    char message[MESSAGE_SIZE];
    if (reference_check(s->core.values + VR_mode, message, sizeof message)) {
        slave_error(s, "invalid parameter: %s", message);
        return -1;
    }
    return 0;
}

int model_outputs(Slave *s, const ValueReference vr[], size_t nvr)
{
    ReferenceData *m = s->model;
    char message[MESSAGE_SIZE];
    (void)vr; (void)nvr;
    if (m->valid && m->at == s->core.time && !s->core.dirty) return 0;
    if (reference_check(s->core.values + VR_mode, message, sizeof message)) {
        slave_error(s, "cannot compute the reference: %s", message);
        return -1;
    }
    reference_evaluate(s->core.values + VR_mode, s->core.time, s->core.values + VR_x_ref);
    m->valid = 1;
    m->at = s->core.time;
    s->core.dirty = 0;
    return 0;
}

int model_step(Slave *s, double t, double h)
{
    if (!isfinite(t + h)) {
        char text[32];
        format_repr(t + h, text, sizeof text);
        slave_error(s, "time %s is not finite", text);
        return -1;
    }
    return 0;
}
