/* The pose reference: omnimav_fmu.reference.Reference in C (see kernels.h). */
#include <math.h>
#include <stdio.h>

enum { SET_POINT, CIRCLE, CIRCLE_ATTITUDE };

int reference_check(const double params[N_REFERENCE], char *message, size_t size)
{
    char text[32];
    double mode = params[REF_MODE];
    if (mode != SET_POINT && mode != CIRCLE && mode != CIRCLE_ATTITUDE) {
        snprintf(message, size, "reference mode must be 0, 1 or 2, got %.17g", mode);
        return -1;
    }
    for (int i = 0; i < N_REFERENCE; ++i)
        if (i != REF_MODE && !isfinite(params[i])) {
            format_repr(params[i], text, sizeof text);
            snprintf(message, size, "reference parameter %s must be finite, got %s", REFERENCE_NAMES[i], text);
            return -1;
        }
    if (!(params[REF_RADIUS] > 0.0)) {
        format_repr(params[REF_RADIUS], text, sizeof text);
        snprintf(message, size, "reference parameter radius must be > 0, got %s", text);
        return -1;
    }
    return 0;
}

/* amplitude * sin(rate t + phase) and its derivatives 0..4 into out[0..4] (reference._harmonic). */
static void harmonic(double amplitude, double rate, double t, double phase, double *out)
{
    for (int k = 0; k < 5; ++k) out[k] = amplitude * pow(rate, k) * sin(rate * t + phase + k * M_PI / 2);
}

void reference_evaluate(const double params[N_REFERENCE], double t, double Y[15])
{
    for (int i = 0; i < 15; ++i) Y[i] = 0.0;
    if (params[REF_MODE] == SET_POINT) {
        Y[0] = params[REF_X_TARGET];
        Y[5] = params[REF_Y_TARGET];
        Y[10] = params[REF_PHI_TARGET];
        return;
    }
    harmonic(params[REF_RADIUS], params[REF_RATE], t, M_PI / 2, Y);
    harmonic(params[REF_RADIUS], params[REF_RATE], t, 0.0, Y + 5);
    Y[0] += params[REF_X_CENTER];
    Y[5] += params[REF_Y_CENTER];
    if (params[REF_MODE] == CIRCLE_ATTITUDE) harmonic(params[REF_PHI_AMPLITUDE], params[REF_PHI_RATE], t, 0.0, Y + 10);
}
