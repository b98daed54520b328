/* What every native FMU source shares: the visibility and printf-check macros, and the compiled
 * kernels of omnimav_fmu (kernels.h: generated with the kernel source kernels.c, which holds the
 * models' behaviour; the models here are adapters over it). */
#ifndef OMNIMAV_COMMON_H
#define OMNIMAV_COMMON_H

#include <stddef.h>

/* Every internal function is declared INTERNAL: only the FMI functions (FMI2_Export, FMI3_Export)
 * leave the shared library, however its sources are compiled, so that no internal name binds to a
 * host's or libc's symbol of the same name. The ELF linker gives a symbol the most constraining
 * visibility of its declarations, which hides the kernels (kernels.c) too. */
#if defined(__GNUC__) && !defined(_WIN32)
#define INTERNAL __attribute__((visibility("hidden")))
#else
#define INTERNAL
#endif

/* printf-style argument checks where the compiler has them. */
#ifdef __GNUC__
#define PRINTF_LIKE(format_index, first_index) __attribute__((format(printf, format_index, first_index)))
#else
#define PRINTF_LIKE(format_index, first_index)
#endif

#define KERNEL_API INTERNAL
#include "kernels.h"

#endif
