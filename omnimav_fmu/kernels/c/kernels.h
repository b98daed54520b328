/* The C kernels of one vehicle configuration: the dynamics, and every behaviour of the FMUs' models
 * (parameter checks, the plant step, the reference, the control law and the sampled controller),
 * with their messages. One implementation: the library's compiled path (omnimav_fmu/kernels/
 * compiled.py, through ctypes), the PythonFMU slaves (over that path) and the native FMUs
 * (fmu_src/native/, linked in) all run it. The readable Python in omnimav_fmu/ (vehicle.py,
 * integrate.py, reference.py, controller.py, sampled.py) is the reference where no compiler exists
 * and the tests' oracle.
 *
 * Above this part, generated from the Python owners (omnimav_fmu/kernels/c_header.py): the sizes
 * (NQ, NU, NX, N_P, ...), the limits and messages (MAX_SUBSTEPS, SINGULAR_RCOND, KERNEL_FAILURE),
 * the names (SCALAR_NAMES, STATE_NAMES, INPUT_NAMES, REFERENCE_NAMES) and the structs that cross
 * to Python. Every message buffer holds `size` bytes (MESSAGE_SIZE from Python); "" is no message.
 * Return codes: 0 ok, -1 failed (with the message). */

/* A build that links these kernels into a larger library (the FMUs) defines KERNEL_API to hide them. */
#ifndef KERNEL_API
#define KERNEL_API
#endif

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ------------------------------------------------------------------------- text.c */
/* Python's repr() of a float: the shortest digits that read back, "1.0" not "1", "nan", "inf". */
KERNEL_API void format_repr(double value, char *buffer, size_t size);
/* Append printf-formatted text to the string in buffer (cut at size). */
KERNEL_API void append_text(char *buffer, size_t size, const char *format, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* --------------------------------------------------------------------- dynamics.c */
/* q'' at (q, q') with inputs u (negative thrusts as given) and pose disturbance d (Vehicle.accelerations). */
KERNEL_API int accelerations(const double *q, const double *qd, const double *u, const double *d, const double *p,
                             double *qdd);
/* x after nsub RK4 sub-steps over h with u and d held (integrate.python_advance). */
KERNEL_API int rk4_advance(const double *x0, const double *u, const double *d, double h, int nsub, const double *p,
                       double *x);
/* (q'', q''', q'''') for the input jets (u, u', u'') (Vehicle.derivative_jets). */
KERNEL_API int derivative_jets(const double *q, const double *qd, const double *u, const double *ud, const double *udd,
                               const double *p, double *out);
#if EXTENDED
/* Drift y^(1..4) at w = 0 (4 x 3) and then D (3 x 3), row-major (extension.input_coefficients). */
KERNEL_API int extended_coefficients(const double *x, const double *z, const double *p, double *out);
#endif

/* --------------------------------------------------------------- vehicle_params.c */
/* VehicleParams' checks: finite; b_f >= 0, the others > 0 ("parameter m_b must be > 0, got -1.0"). */
KERNEL_API int vehicle_params_check(const double scalars[N_SCALARS], char *message, size_t size);
/* The kernel parameter vector (scalars, gamma_i = 2 pi (i - 1) / N, theta_l_i = 0): VehicleParams.vector. */
KERNEL_API void vehicle_params_vector(const double scalars[N_SCALARS], double p[N_P]);

/* ------------------------------------------------------------------------ plant.c */
/* The sampled plant (omnimav_fmu.sampled.SampledPlant): check the parameters and max_step, fill m. */
KERNEL_API int plant_setup(PlantModel *m, const double scalars[N_SCALARS], double max_step, char *message,
                           size_t size);
/* The inputs as commanded with negative thrusts clamped at 0 into u; bit i set: thrust i was negative. */
KERNEL_API unsigned plant_clamp(const double command[NU], double u[NU]);
/* Count the negative thrusts of `command` in s->clamp_count; warning: one line per thrust that has
 * just become negative (a clamping episode starts), "" if none. */
KERNEL_API void plant_count_clamps(PlantState *s, const double command[NU], double t, char *warning, size_t size);
/* doStep(t, h): count the clamps (plant_count_clamps), advance s->x over h by ceil(h / max_step) RK4
 * sub-steps with the clamped inputs and d held; on failure (too many sub-steps, the kernels fail,
 * a non-finite state) s->x is kept and error says why. */
KERNEL_API int plant_step(const PlantModel *m, PlantState *s, const double command[NU], const double d[3], double t,
                          double h, char *warning, char *error, size_t size);
/* Model Exchange: dx/dt at x with the clamped inputs and d (error names t and any non-finite derivative). */
KERNEL_API int plant_derivatives(const double p[N_P], const double x[NX], const double command[NU], const double d[3],
                                 double t, double dx[NX], char *error, size_t size);

/* -------------------------------------------------------------------- reference.c */
/* Reference.__post_init__: the mode is 0, 1 or 2, the others finite, radius > 0. */
KERNEL_API int reference_check(const double params[N_REFERENCE], char *message, size_t size);
/* Reference.evaluate: the pose reference and its derivatives 0..4 at t, 3 x 5 row-major (rows x, y, phi). */
KERNEL_API void reference_evaluate(const double params[N_REFERENCE], double t, double Y[15]);

#if EXTENDED
/* -------------------------------------------------------------------------- law.c */
/* FeedbackLinearizingController.__init__ from the kernel parameter vector p of checked parameters, the
 * gains (k_0..k_3) and the law's (k_I, k_0..k_3; k_I = 0 without integral action): the nominal
 * hover's D must be usable. */
KERNEL_API int law_build(ControlLaw *law, const double p[N_P], const double gains[4],
                         const double law_gains[5], int integral_action, char *message, size_t size);
/* law_build from poles, with the controller FMU's parameter checks (vehicle
 * parameters, each pole < 0, integral_pole < 0, a usable D at the nominal hover); integral_action
 * != 0 adds integral_pole as the fifth pole. */
KERNEL_API int law_setup(ControlLaw *law, const double scalars[N_SCALARS], const double poles[4], int integral_action,
                         double integral_pole, char *message, size_t size);
/* FeedbackLinearizingController.consistent_state: z matched to x (10) and ref (3 x 5 row-major). */
KERNEL_API int law_consistent_state(const ControlLaw *law, const double x[NX], const double ref[15], double z[4]);
/* FeedbackLinearizingController.evaluate; previous: NULL or the side of the previous sample;
 * integral: sigma (read with integral action only). -1 with out->message when the kernels fail. */
KERNEL_API int law_evaluate(const ControlLaw *law, const double x[NX], const double z[4], const double ref[15],
                            const double *previous, const double integral[3], LawOutput *out);
/* FeedbackLinearizingController.consistent_integral: the bumpless integrator state. */
KERNEL_API int law_consistent_integral(const ControlLaw *law, const double x[NX], const double z[4],
                                       const double ref[15], double integral[3]);
/* FeedbackLinearizingController.advance_integral: sigma + h e + h^2/2 e', or sigma when out is
 * singular or a thrust command is negative (anti-windup). */
KERNEL_API void law_advance_integral(const double integral[3], const LawOutput *out, double h, double next[3]);
/* FeedbackLinearizingController.advance: z after h with (v_1, v_2) = w[0..1] held. */
KERNEL_API void law_advance(const double z[4], const double w[3], double h, double z_next[4]);

/* ------------------------------------------------------------------- controller.c */
/* The sampled controller (omnimav_fmu.sampled.SampledController) over a law: s->z at hover and
 * nothing evaluated (before a start). */
KERNEL_API void controller_reset(const ControlLaw *law, ControllerState *s);
/* Start at (x, ref): z consistent with them, sigma bumpless (integral action), no previous side. */
KERNEL_API int controller_start(const ControlLaw *law, ControllerState *s, const double x[NX], const double ref[15],
                                char *error, size_t size);
/* The law at (x, ref) and s->z into s->out unless s->current (the inputs changed: clear it);
 * warning: the first evaluation of a singular episode says why, at time t. */
KERNEL_API int controller_evaluate(const ControlLaw *law, ControllerState *s, const double x[NX], const double ref[15],
                                   double t, char *warning, char *error, size_t size);
/* doStep(t, h): evaluate, then advance z (and sigma) over h with w held; refuses a non-finite w. */
KERNEL_API int controller_step(const ControlLaw *law, ControllerState *s, const double x[NX], const double ref[15],
                               double t, double h, char *warning, char *error, size_t size);
#endif
