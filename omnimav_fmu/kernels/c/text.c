/* Number formatting for the kernels' messages. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

void append_text(char *buffer, size_t size, const char *format, ...)
{
    size_t used = strlen(buffer);
    va_list args;
    if (used + 1 >= size) return;
    va_start(args, format);
    vsnprintf(buffer + used, size - used, format, args);
    va_end(args);
}
