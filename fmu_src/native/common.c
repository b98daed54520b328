/* See common.h. */
#include "common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const SCALAR_NAMES[N_SCALARS] = {"m_b", "m_p", "I_b", "I_p", "a", "b", "c", "a11", "b_f", "g"};

void format_repr(double value, char *buffer, size_t size)
{
    if (isnan(value)) { snprintf(buffer, size, "nan"); return; }
    if (isinf(value)) { snprintf(buffer, size, value > 0 ? "inf" : "-inf"); return; }
    for (int digits = 1; digits <= 17; ++digits) {
        snprintf(buffer, size, "%.*g", digits, value);
        if (strtod(buffer, NULL) == value) break;
    }
    if (!strpbrk(buffer, ".e") && strlen(buffer) + 3 <= size) strcat(buffer, ".0");
}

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

void vehicle_params_vector(const double scalars[N_SCALARS], int n_links, double *p)
{
    for (int i = 0; i < N_SCALARS; ++i) p[i] = scalars[i];
    for (int i = 0; i < n_links; ++i) {
        p[N_SCALARS + i] = 2.0 * M_PI * i / n_links;
        p[N_SCALARS + n_links + i] = 0.0;
    }
}
