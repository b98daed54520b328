/* The dynamic feedback-linearising control law: omnimav_fmu.controller.FeedbackLinearizingController
 * in C (see kernels.h). Each function names the Python function it mirrors; the decoupling matrix
 * and the output derivatives come from extended_coefficients (dynamics.c). */
#if EXTENDED
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------------------- messages */

/* Python's format(value, ".3g"): C's "%.3g", except that every NaN prints as "nan". */
static void format_g3(double value, char *text, size_t size)
{
    if (isnan(value)) snprintf(text, size, "nan");
    else snprintf(text, size, "%.3g", value);
}

/* Append Python's repr of a list of n numbers, each printed by item: "[a, b, c]". */
static void append_list(char *buffer, size_t size, const double *values, int n,
                        void (*item)(double, char *, size_t))
{
    char text[40];
    append_text(buffer, size, "[");
    for (int i = 0; i < n; ++i) {
        item(values[i], text, sizeof text);
        append_text(buffer, size, "%s%s", i ? ", " : "", text);
    }
    append_text(buffer, size, "]");
}

/* controller._where: the two quantities whose vanishing makes D singular. */
static void describe_where(const double x[NX], const double z[4], char *text, size_t size)
{
    char u_ns[32], cosine[32];
    format_g3(z[1], u_ns, sizeof u_ns);
    format_g3(cos(x[3]), cosine, sizeof cosine);
    snprintf(text, size, "u_Ns = %s N, cos(theta_1) = %s", u_ns, cosine);
}

/* ---------------------------------------------------------------------- linear algebra */

/* LU factors with partial pivoting of a 3x3 row-major matrix (LAPACK getrf, as numpy.linalg). */
typedef struct {
    double a[9];  /* rows exchanged; L below the diagonal (unit diagonal), U on and above it */
    int piv[3];   /* the row exchanged with row k at step k */
    double sign;  /* sign of the row permutation */
} Lu3;

/* getrf: factor A. Like getrf it completes on a zero pivot and reports it (numpy's
 * LinAlgError "Singular matrix"): 0, or -1. */
static int lu_factor(const double A[9], Lu3 *f)
{
    int status = 0;
    memcpy(f->a, A, sizeof f->a);
    f->sign = 1.0;
    for (int k = 0; k < 3; ++k) {
        int p = k;
        for (int i = k + 1; i < 3; ++i)
            if (fabs(f->a[i * 3 + k]) > fabs(f->a[p * 3 + k])) p = i;
        f->piv[k] = p;
        if (p != k) {
            for (int j = 0; j < 3; ++j) {
                double t = f->a[k * 3 + j]; f->a[k * 3 + j] = f->a[p * 3 + j]; f->a[p * 3 + j] = t;
            }
            f->sign = -f->sign;
        }
        if (f->a[k * 3 + k] == 0.0) { status = -1; continue; }  /* the column below is zero too */
        for (int i = k + 1; i < 3; ++i) {
            double l = f->a[i * 3 + k] / f->a[k * 3 + k];
            f->a[i * 3 + k] = l;
            for (int j = k + 1; j < 3; ++j) f->a[i * 3 + j] -= l * f->a[k * 3 + j];
        }
    }
    return status;
}

/* getrs: x = A^-1 b from the factors of A. */
static void lu_solve(const Lu3 *f, const double b[3], double x[3])
{
    double y[3] = {b[0], b[1], b[2]};
    for (int k = 0; k < 3; ++k) {
        double t = y[k]; y[k] = y[f->piv[k]]; y[f->piv[k]] = t;
    }
    for (int k = 0; k < 3; ++k)
        for (int i = k + 1; i < 3; ++i) y[i] -= f->a[i * 3 + k] * y[k];
    for (int i = 2; i >= 0; --i) {
        double s = y[i];
        for (int j = i + 1; j < 3; ++j) s -= f->a[i * 3 + j] * y[j];
        x[i] = y[i] = s / f->a[i * 3 + i];
    }
}

/* numpy.linalg.det from the factors: the permutation's sign times U's diagonal. */
static double lu_det(const Lu3 *f)
{
    return f->sign * f->a[0] * f->a[4] * f->a[8];
}

/* 1-norm of a 3x3 row-major matrix: the largest column sum of |a_ij| (np.abs(A).sum(axis=0).max()). */
static double norm1(const double A[9])
{
    double best = 0.0;
    for (int j = 0; j < 3; ++j) {
        double s = fabs(A[j]) + fabs(A[3 + j]) + fabs(A[6 + j]);
        if (s > best) best = s;
    }
    return best;
}

/* Column norms of a 3x3 row-major matrix (np.sqrt((A * A).sum(axis=0))). */
static void column_norms(const double A[9], double norms[3])
{
    for (int j = 0; j < 3; ++j) norms[j] = sqrt(A[j] * A[j] + A[3 + j] * A[3 + j] + A[6 + j] * A[6 + j]);
}

/* np.linalg.lstsq(A, b, rcond=None)[0] for a 3x2 row-major A: the minimum-norm least-squares
 * solution from the SVD of A (one-sided Jacobi), singular values <= 3 DBL_EPSILON times the
 * largest counting as zero. */
static void lstsq32(const double A[6], const double b[3], double x[2])
{
    double a[2][3], v[2][2] = {{1.0, 0.0}, {0.0, 1.0}}, sigma[2];  /* columns of A V and of V */
    for (int i = 0; i < 3; ++i) { a[0][i] = A[i * 2]; a[1][i] = A[i * 2 + 1]; }
    for (int sweep = 0; sweep < 30; ++sweep) {  /* rotate the columns until orthogonal */
        double alpha = 0.0, beta = 0.0, gamma = 0.0, zeta, t, c, s;
        for (int i = 0; i < 3; ++i) {
            alpha += a[0][i] * a[0][i]; beta += a[1][i] * a[1][i]; gamma += a[0][i] * a[1][i];
        }
        if (!(fabs(gamma) > DBL_EPSILON * sqrt(alpha * beta))) break;
        zeta = (beta - alpha) / (2.0 * gamma);
        t = copysign(1.0, zeta) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
        c = 1.0 / sqrt(1.0 + t * t);
        s = c * t;
        for (int i = 0; i < 3; ++i) {
            double p = a[0][i], q = a[1][i];
            a[0][i] = c * p - s * q; a[1][i] = s * p + c * q;
        }
        for (int i = 0; i < 2; ++i) {
            double p = v[0][i], q = v[1][i];
            v[0][i] = c * p - s * q; v[1][i] = s * p + c * q;
        }
    }
    for (int j = 0; j < 2; ++j) sigma[j] = sqrt(a[j][0] * a[j][0] + a[j][1] * a[j][1] + a[j][2] * a[j][2]);
    x[0] = x[1] = 0.0;
    for (int j = 0; j < 2; ++j) {
        double projection;
        if (!(sigma[j] > 3.0 * DBL_EPSILON * fmax(sigma[0], sigma[1]))) continue;
        projection = (a[j][0] * b[0] + a[j][1] * b[1] + a[j][2] * b[2]) / (sigma[j] * sigma[j]);
        x[0] += v[j][0] * projection;
        x[1] += v[j][1] * projection;
    }
}

/* --------------------------------------------------------------------------- the law */

/* controller.conditioning: reciprocal 1-norm condition number of D with column j divided by
 * scale[j]; reason "" or why D counts as singular. */
static double conditioning(const double x[NX], const double z[4], const double D[9], const double scale[3],
                           char *reason, size_t size)
{
    double norms[3], Dn[9], inverse[9], condition = 0.0;
    char where[96], text[32];
    Lu3 f;
    reason[0] = '\0';
    for (int i = 0; i < 9; ++i)
        if (!isfinite(D[i])) {
            snprintf(reason, size, "decoupling matrix D is not finite");
            return 0.0;
        }
    column_norms(D, norms);
    if (norms[0] == 0.0 || norms[1] == 0.0 || norms[2] == 0.0) {
        describe_where(x, z, where, sizeof where);
        snprintf(reason, size, "decoupling matrix D has a zero column (%s)", where);
        return 0.0;
    }
    for (int i = 0; i < 9; ++i) Dn[i] = D[i] / scale[i % 3];
    if (lu_factor(Dn, &f) == 0) {  /* else numpy.linalg.inv raises LinAlgError: condition 0 */
        for (int j = 0; j < 3; ++j) {
            double unit[3] = {0.0, 0.0, 0.0}, column[3];
            unit[j] = 1.0;
            lu_solve(&f, unit, column);
            for (int i = 0; i < 3; ++i) inverse[i * 3 + j] = column[i];
        }
        condition = 1.0 / (norm1(Dn) * norm1(inverse));
    }
    if (!(condition >= SINGULAR_RCOND)) {
        describe_where(x, z, where, sizeof where);
        format_g3(condition, text, sizeof text);
        snprintf(reason, size, "decoupling matrix D is singular (1/cond = %s; %s)", text, where);
    }
    return condition;
}

/* controller.crossing: why the state crossed the singular set between the samples whose sides
 * are previous and side (reason left "" if it did not). */
static void crossing(const double previous[3], const double side[3], char *reason, size_t size)
{
    static const char *const names[2] = {"u_Ns", "cos(theta_1)"}, *const units[2] = {" N", ""};
    int changed = 0;
    if (!(previous[0] * side[0] < 0.0)) return;
    snprintf(reason, size, "crossed the singular set of D between two samples: ");
    for (int k = 0; k < 2; ++k) {
        double a = previous[k + 1], b = side[k + 1];
        char from[32], to[32];
        if (!(a * b <= 0.0)) continue;
        format_g3(a, from, sizeof from);
        format_g3(b, to, sizeof to);
        append_text(reason, size, "%s%s went from %s%s to %s%s", changed++ ? " and " : "", names[k], from, units[k],
               to, units[k]);
    }
    if (!changed) append_text(reason, size, "det D changed sign");
}

/* controller.regularised_solve: bounded least squares (D^T D + eps I) w = D^T target, non-finite
 * entries read as 0 (np.nan_to_num), eps = SINGULAR_RCOND * max(|D|_F^2, 1). */
static void regularised_solve(const double D[9], const double target[3], double w[3])
{
    double A[9], b[3], normal[9], rhs[3], total = 0.0, eps;
    Lu3 f;
    for (int i = 0; i < 9; ++i) {
        A[i] = isfinite(D[i]) ? D[i] : 0.0;
        total += A[i] * A[i];
    }
    for (int i = 0; i < 3; ++i) b[i] = isfinite(target[i]) ? target[i] : 0.0;
    eps = SINGULAR_RCOND * fmax(total, 1.0);
    for (int i = 0; i < 3; ++i) {
        rhs[i] = 0.0;
        for (int k = 0; k < 3; ++k) rhs[i] += A[k * 3 + i] * b[k];
        for (int j = 0; j < 3; ++j) {
            double s = 0.0;
            for (int k = 0; k < 3; ++k) s += A[k * 3 + i] * A[k * 3 + j];
            normal[i * 3 + j] = s + (i == j ? eps : 0.0);
        }
    }
    lu_factor(normal, &f);  /* positive definite (eps >= SINGULAR_RCOND): no zero pivot */
    lu_solve(&f, rhs, w);
}

/* One row of extension.output_derivatives at w = 0: y^(row + 1) of the extended system, from the
 * drift of extended_coefficients. 0, or -1 (kernel failure). */
static int output_derivative(const ControlLaw *law, const double x[NX], const double z[4], int row, double y[3])
{
    double coefficients[21];
    if (extended_coefficients(x, z, law->p, coefficients)) return -1;
    memcpy(y, coefficients + 3 * row, 3 * sizeof(double));
    return 0;
}

/* controller.gains_from_poles for n <= 5 real poles: np.poly (sequential convolution with
 * [1, -p_i]), then gains[k] = the coefficient of s^k, k < n. */
static void gains_from_poles(const double *poles, int n, double *gains)
{
    double a[6] = {1.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < n; ++i)
        for (int k = i + 1; k >= 1; --k) a[k] -= poles[i] * a[k - 1];
    for (int k = 0; k < n; ++k) gains[k] = a[n - k];
}

/* FeedbackLinearizingController._hover_column_norms: the column norms of D at the nominal hover
 * (equilibrium at the origin, z = law->hover_z) into law->column_scale; 0, or -1 with its
 * message when the kernel fails or a norm is zero or not finite. */
static int hover_column_norms(ControlLaw *law, char *message, size_t size)
{
    double x[NX] = {0.0}, coefficients[21];
    char reason[MESSAGE_SIZE] = "", text[32];
    int changed = 0;
    if (extended_coefficients(x, law->hover_z, law->p, coefficients)) {
        snprintf(reason, sizeof reason, "extended_coefficients: %s", KERNEL_FAILURE);
    } else {
        int usable = 1;
        column_norms(coefficients + 12, law->column_scale);
        for (int j = 0; j < 3; ++j) usable = usable && isfinite(law->column_scale[j]) && law->column_scale[j] != 0.0;
        if (usable) return 0;
        snprintf(reason, sizeof reason, "D at hover has column norms ");
        append_list(reason, sizeof reason, law->column_scale, 3, format_repr);
    }
    snprintf(message, size, "the controller's nominal model (parameters ");
    for (int i = 0; i < N_SCALARS; ++i) {  /* the dict of the parameters that differ from Table I */
        if (law->p[i] == SCALAR_DEFAULTS[i]) continue;
        format_repr(law->p[i], text, sizeof text);
        append_text(message, size, "%s'%s': %s", changed++ ? ", " : "{", SCALAR_NAMES[i], text);
    }
    append_text(message, size, "%s) has no usable decoupling matrix at hover: %s", changed ? "}" : "as Table I", reason);
    return -1;
}

int law_build(ControlLaw *law, const double p[N_P], const double gains[4], const double law_gains[5],
              int integral_action, char *message, size_t size)
{
    if (size) message[0] = '\0';
    memset(law, 0, sizeof *law);
    memcpy(law->p, p, sizeof law->p);
    /* initial_state: Vehicle.hover_inputs, every thrust m_tot g / N */
    law->hover_z[0] = law->hover_z[1] = (p[P_M_B] + 2.0 * p[P_M_P]) * p[P_G] / 2.0;
    memcpy(law->gains, gains, sizeof law->gains);
    memcpy(law->law_gains, law_gains, sizeof law->law_gains);
    law->integral_action = integral_action != 0;
    return hover_column_norms(law, message, size);
}

int law_setup(ControlLaw *law, const double scalars[N_SCALARS], const double poles[4], int integral_action,
              double integral_pole, char *message, size_t size)
{
    char text[32];
    double five[5], gains[4], law_gains[5], p[N_P];
    if (size) message[0] = '\0';
    if (vehicle_params_check(scalars, message, size)) return -1;
    for (int i = 0; i < 4; ++i)
        if (!(poles[i] < 0.0)) {
            format_repr(poles[i], text, sizeof text);
            snprintf(message, size, "parameter pole[%d] must be < 0 (stable error dynamics), got %s", i + 1, text);
            return -1;
        }
    if (!(integral_pole < 0.0)) {
        format_repr(integral_pole, text, sizeof text);
        snprintf(message, size, "parameter integral_pole must be < 0 (a stable integral mode), got %s", text);
        return -1;
    }
    for (int i = 0; i < 4; ++i)
        if (!isfinite(poles[i])) {  /* gains_from_poles */
            snprintf(message, size, "poles must be finite, got ");
            append_list(message, size, poles, 4, format_repr);
            return -1;
        }
    gains_from_poles(poles, 4, gains);
    memcpy(five, poles, 4 * sizeof(double));
    five[4] = integral_pole;
    if (integral_action) {
        gains_from_poles(five, 5, law_gains);
    } else {
        law_gains[0] = 0.0;
        memcpy(law_gains + 1, gains, sizeof gains);
    }
    vehicle_params_vector(scalars, p);
    return law_build(law, p, gains, law_gains, integral_action, message, size);
}

int law_consistent_state(const ControlLaw *law, const double x[NX], const double ref[15], double z[4])
{
    memset(z, 0, 4 * sizeof(double));
    for (int order = 2; order <= 3; ++order) {
        int first = 2 * (order - 2);  /* (u_1, u_Ns) from y'' = ref'', then their rates from y''' = ref''' */
        double base[3], A[6], b[3], step[2];
        if (output_derivative(law, x, z, order - 1, base)) return -1;
        for (int c = 0; c < 2; ++c) {  /* y^(order) is affine in z[first + c]: unit steps give the columns */
            double unit[4], column[3];
            memcpy(unit, z, sizeof unit);
            unit[first + c] += 1.0;
            if (output_derivative(law, x, unit, order - 1, column)) return -1;
            for (int i = 0; i < 3; ++i) A[i * 2 + c] = column[i] - base[i];
        }
        for (int i = 0; i < 3; ++i) b[i] = ref[i * 5 + order] - base[i];
        lstsq32(A, b, step);
        z[first] += step[0];
        z[first + 1] += step[1];
    }
    return 0;
}

int law_evaluate(const ControlLaw *law, const double x[NX], const double z[4], const double ref[15],
                 const double *previous, const double integral[3], LawOutput *out)
{
    double coefficients[21], target[3], det = 0.0;
    const double *drift = coefficients, *D = coefficients + 12;  /* y^(1..4) at w = 0 (4 x 3), D (3 x 3) */
    memset(out, 0, sizeof *out);
    if (extended_coefficients(x, z, law->p, coefficients)) {
        snprintf(out->message, sizeof out->message, "extended_coefficients: %s", KERNEL_FAILURE);
        return -1;
    }
    /* target = ref'''' + errors @ gains (+ k_I sigma) - b, errors = ref[:, :4] - y^(0..3) */
    for (int i = 0; i < 3; ++i) {
        double feedback = 0.0;
        for (int k = 0; k < 4; ++k) {
            double e = ref[i * 5 + k] - (k == 0 ? x[i] : drift[(k - 1) * 3 + i]);
            out->errors[i * 4 + k] = e;
            feedback += e * law->law_gains[k + 1];
        }
        target[i] = law->integral_action ? ref[i * 5 + 4] + feedback + law->law_gains[0] * integral[i] - drift[9 + i]
                                         : ref[i * 5 + 4] + feedback - drift[9 + i];
    }
    out->condition = conditioning(x, z, D, law->column_scale, out->message, sizeof out->message);
    if (out->message[0]) {
        regularised_solve(D, target, out->w);
    } else {
        Lu3 f;
        lu_factor(D, &f);  /* no zero pivot: condition >= SINGULAR_RCOND */
        lu_solve(&f, target, out->w);
        det = lu_det(&f);
    }
    memcpy(out->derivatives, drift, sizeof out->derivatives);
    out->u[0] = z[0];
    out->u[1] = z[1];
    out->u[2] = out->w[2];
    out->side[0] = isfinite(det) ? (double)((det > 0.0) - (det < 0.0)) : 0.0;
    out->side[1] = z[1];
    out->side[2] = cos(x[3]);
    if (!out->message[0] && previous) crossing(previous, out->side, out->message, sizeof out->message);
    out->singular = out->message[0] != '\0';
    return 0;
}

int law_consistent_integral(const ControlLaw *law, const double x[NX], const double z[4], const double ref[15],
                            double integral[3])
{
    static const double zero[3] = {0.0, 0.0, 0.0};
    const double *k = law->gains;
    LawOutput out;
    if (law_evaluate(law, x, z, ref, NULL, zero, &out)) return -1;
    for (int i = 0; i < 3; ++i) {
        const double *e = out.errors + 4 * i;
        integral[i] = -(e[3] + k[3] * e[2] + k[2] * e[1] + k[1] * e[0]) / k[0];
    }
    return 0;
}

void law_advance_integral(const double integral[3], const LawOutput *out, double h, double next[3])
{
    int frozen = out->singular || out->u[0] < 0.0 || out->u[1] < 0.0;  /* anti-windup */
    for (int i = 0; i < 3; ++i)
        next[i] = frozen ? integral[i] : integral[i] + h * out->errors[i * 4] + 0.5 * h * h * out->errors[i * 4 + 1];
}

void law_advance(const double z[4], const double w[3], double h, double z_next[4])
{
    double v1 = w[0], v2 = w[1];
    z_next[0] = z[0] + h * z[2] + 0.5 * h * h * v1;
    z_next[1] = z[1] + h * z[3] + 0.5 * h * h * v2;
    z_next[2] = z[2] + h * v1;
    z_next[3] = z[3] + h * v2;
}
#endif
