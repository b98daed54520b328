/* The vehicle parameters' checks and the kernel parameter vector (omnimav_fmu.params.VehicleParams). */
#include <math.h>
#include <stdio.h>

int vehicle_params_check(const double scalars[N_SCALARS], char *message, size_t size)
{
    char text[32];
    for (int i = 0; i < N_SCALARS; ++i) {
        double v = scalars[i];
        format_repr(v, text, sizeof text);
        if (!isfinite(v)) {
            snprintf(message, size, "parameter %s must be finite, got %s", SCALAR_NAMES[i], text);
            return -1;
        }
        if (i == P_B_F ? v < 0.0 : v <= 0.0) {
            snprintf(message, size, "parameter %s must be %s 0, got %s", SCALAR_NAMES[i], i == P_B_F ? ">=" : ">", text);
            return -1;
        }
    }
    return 0;
}

void vehicle_params_vector(const double scalars[N_SCALARS], double p[N_P])
{
    for (int i = 0; i < N_SCALARS; ++i) p[i] = scalars[i];
    for (int i = 0; i < N_LINKS; ++i) {
        p[N_SCALARS + i] = 2.0 * M_PI * i / N_LINKS;
        p[N_SCALARS + N_LINKS + i] = 0.0;
    }
}
