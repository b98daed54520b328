/* The dynamics: linear solves, accelerations, the RK4 advance and the output derivatives of the
 * extended system, over the generated k_mass_matrix, k_rhs, k_jets1 and k_jets2
 * (omnimav_fmu/kernels/c_source.py prints them above). Same algorithms as vehicle.py,
 * integrate.py and extension.py, which stay the reference (and the fallback). */
#include <math.h>
#include <string.h>

#if SERVO
#define NF (NQ - 1)
#else
#define NF NQ
#endif

typedef struct {
    double A[NF * NF];
    int piv[NF];
} factor_t;

/* LU with partial pivoting of the free block of M. */
static int factor(const double *M, factor_t *F)
{
    for (int i = 0; i < NF; ++i)
        for (int j = 0; j < NF; ++j)
            F->A[i * NF + j] = M[i * NQ + j];
    for (int k = 0; k < NF; ++k) {
        int p = k;
        double best = fabs(F->A[k * NF + k]);
        for (int i = k + 1; i < NF; ++i)
            if (fabs(F->A[i * NF + k]) > best) { best = fabs(F->A[i * NF + k]); p = i; }
        if (!(best > 0.0)) return -1;
        F->piv[k] = p;
        if (p != k)
            for (int j = 0; j < NF; ++j) {
                double t = F->A[k * NF + j]; F->A[k * NF + j] = F->A[p * NF + j]; F->A[p * NF + j] = t;
            }
        for (int i = k + 1; i < NF; ++i) {
            double l = F->A[i * NF + k] / F->A[k * NF + k];
            F->A[i * NF + k] = l;
            for (int j = k + 1; j < NF; ++j) F->A[i * NF + j] -= l * F->A[k * NF + j];
        }
    }
    return 0;
}

/* x = M^-1 rhs; for the servo option x[NQ-1] = prescribed and the free rows are solved. */
static void fsolve(const factor_t *F, const double *M, const double *rhs, double prescribed, double *x)
{
    double b[NF];
    for (int i = 0; i < NF; ++i) b[i] = rhs[i];
#if SERVO
    for (int i = 0; i < NF; ++i) b[i] -= M[i * NQ + NQ - 1] * prescribed;
#endif
    /* factor() swaps whole rows (multipliers included), so all swaps come before elimination. */
    for (int k = 0; k < NF; ++k) {
        int p = F->piv[k];
        if (p != k) { double t = b[k]; b[k] = b[p]; b[p] = t; }
    }
    for (int k = 0; k < NF; ++k)
        for (int i = k + 1; i < NF; ++i) b[i] -= F->A[i * NF + k] * b[k];
    for (int i = NF - 1; i >= 0; --i) {
        double s = b[i];
        for (int j = i + 1; j < NF; ++j) s -= F->A[i * NF + j] * b[j];
        b[i] = s / F->A[i * NF + i];
    }
    for (int i = 0; i < NF; ++i) x[i] = b[i];
#if SERVO
    x[NQ - 1] = prescribed;
#else
    (void)M; (void)prescribed;
#endif
}

int accelerations(const double *q, const double *qd, const double *u, const double *d, const double *p, double *qdd)
{
    double M[NQ * NQ], r[NQ];
    factor_t F;
    k_mass_matrix(q, p, M);
    if (factor(M, &F)) return -1;
    k_rhs(q, qd, u, p, r);
    fsolve(&F, M, r, u[NU - 1], qdd);
    for (int i = 0; i < 3; ++i) qdd[i] += d[i];
    return 0;
}

static int derivative(const double *x, const double *u, const double *d, const double *p, double *dx)
{
    memcpy(dx, x + NQ, NQ * sizeof(double));
    return accelerations(x, x + NQ, u, d, p, dx + NQ);
}

int rk4_advance(const double *x0, const double *u, const double *d, double h, int nsub, const double *p, double *x)
{
    double k1[2 * NQ], k2[2 * NQ], k3[2 * NQ], k4[2 * NQ], s[2 * NQ];
    double dt = h / nsub;
    memcpy(x, x0, 2 * NQ * sizeof(double));
    for (int n = 0; n < nsub; ++n) {
        if (derivative(x, u, d, p, k1)) return -1;
        for (int i = 0; i < 2 * NQ; ++i) s[i] = x[i] + 0.5 * dt * k1[i];
        if (derivative(s, u, d, p, k2)) return -1;
        for (int i = 0; i < 2 * NQ; ++i) s[i] = x[i] + 0.5 * dt * k2[i];
        if (derivative(s, u, d, p, k3)) return -1;
        for (int i = 0; i < 2 * NQ; ++i) s[i] = x[i] + dt * k3[i];
        if (derivative(s, u, d, p, k4)) return -1;
        for (int i = 0; i < 2 * NQ; ++i) x[i] = x[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return 0;
}

/* q'', q''', q'''' for input jets (u, u', u'') given a factored M (see Vehicle.derivative_jets). */
static void jets_factored(const double *q, const double *qd, const double *u, const double *ud, const double *udd,
                          const double *p, const double *M, const factor_t *F, double *out)
{
    double r[NQ], j1[NQ * NQ + NQ], j2[NQ * NQ + NQ], rhs[NQ];
    double *qdd = out, *qddd = out + NQ, *qdddd = out + 2 * NQ;
    k_rhs(q, qd, u, p, r);
    fsolve(F, M, r, u[NU - 1], qdd);
    k_jets1(q, qd, qdd, u, ud, p, j1);
    for (int i = 0; i < NQ; ++i) {
        double s = j1[NQ * NQ + i];
        for (int j = 0; j < NQ; ++j) s -= j1[i * NQ + j] * qdd[j];
        rhs[i] = s;
    }
    fsolve(F, M, rhs, ud[NU - 1], qddd);
    k_jets2(q, qd, qdd, qddd, u, ud, udd, p, j2);
    for (int i = 0; i < NQ; ++i) {
        double s = j2[NQ * NQ + i];
        for (int j = 0; j < NQ; ++j) s -= 2.0 * j1[i * NQ + j] * qddd[j] + j2[i * NQ + j] * qdd[j];
        rhs[i] = s;
    }
    fsolve(F, M, rhs, udd[NU - 1], qdddd);
}

int derivative_jets(const double *q, const double *qd, const double *u, const double *ud, const double *udd,
                    const double *p, double *out)
{
    double M[NQ * NQ];
    factor_t F;
    k_mass_matrix(q, p, M);
    if (factor(M, &F)) return -1;
    jets_factored(q, qd, u, ud, udd, p, M, &F, out);
    return 0;
}

#if EXTENDED
/* Extended-system output derivatives (extension.output_derivatives) with M already factored. */
static void ext_derivs(const double *x, const double *z, const double *w, const double *p,
                       const double *M, const factor_t *F, double *y)
{
    double u[3] = {z[0], z[1], w[2]}, ud[3] = {z[2], z[3], 0.0}, udd[3] = {w[0], w[1], 0.0};
    double jets[3 * NQ];
    jets_factored(x, x + NQ, u, ud, udd, p, M, F, jets);
    for (int i = 0; i < 3; ++i) {
        y[i] = x[NQ + i];
        y[3 + i] = jets[i];
        y[6 + i] = jets[NQ + i];
        y[9 + i] = jets[2 * NQ + i];
    }
}

/* Drift and decoupling matrix of the extended system (extension.input_coefficients):
 * out = y^(1..4) at w = 0 (4 x 3, row-major) followed by D (3 x 3, row-major). */
int extended_coefficients(const double *x, const double *z, const double *p, double *out)
{
    double M[NQ * NQ], col[12];
    double zero[3] = {0.0, 0.0, 0.0};
    factor_t F;
    k_mass_matrix(x, p, M);
    if (factor(M, &F)) return -1;
    ext_derivs(x, z, zero, p, M, &F, out);
    for (int j = 0; j < 3; ++j) {
        double e[3] = {0.0, 0.0, 0.0};
        e[j] = 1.0;
        ext_derivs(x, z, e, p, M, &F, col);
        for (int i = 0; i < 3; ++i) out[12 + i * 3 + j] = col[9 + i] - out[9 + i];
    }
    return 0;
}
#endif
