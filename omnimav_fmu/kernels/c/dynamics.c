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

/* The jets below q'''': q'', q''' and the first jet kernel's terms, which q'''' needs too. They
 * depend on (u, u') only, not on u''. */
typedef struct {
    double qdd[NQ], qddd[NQ];
    double j1[NQ * NQ + NQ]; /* k_jets1: the matrix (NQ x NQ, row-major) and the vector terms */
} lower_jets_t;

/* q'' and q''' for input jets (u, u') given a factored M (see Vehicle.derivative_jets). */
static void jets_lower(const double *q, const double *qd, const double *u, const double *ud, const double *p,
                       const double *M, const factor_t *F, lower_jets_t *L)
{
    double r[NQ], rhs[NQ];
    k_rhs(q, qd, u, p, r);
    fsolve(F, M, r, u[NU - 1], L->qdd);
    k_jets1(q, qd, L->qdd, u, ud, p, L->j1);
    for (int i = 0; i < NQ; ++i) {
        double s = L->j1[NQ * NQ + i];
        for (int j = 0; j < NQ; ++j) s -= L->j1[i * NQ + j] * L->qdd[j];
        rhs[i] = s;
    }
    fsolve(F, M, rhs, ud[NU - 1], L->qddd);
}

/* q'''' for input jets (u, u', u'') given L = jets_lower(u, u'). */
static void jets_top(const double *q, const double *qd, const double *u, const double *ud, const double *udd,
                     const double *p, const double *M, const factor_t *F, const lower_jets_t *L, double *qdddd)
{
    double j2[NQ * NQ + NQ], rhs[NQ];
    k_jets2(q, qd, L->qdd, L->qddd, u, ud, udd, p, j2);
    for (int i = 0; i < NQ; ++i) {
        double s = j2[NQ * NQ + i];
        for (int j = 0; j < NQ; ++j) s -= 2.0 * L->j1[i * NQ + j] * L->qddd[j] + j2[i * NQ + j] * L->qdd[j];
        rhs[i] = s;
    }
    fsolve(F, M, rhs, udd[NU - 1], qdddd);
}

int derivative_jets(const double *q, const double *qd, const double *u, const double *ud, const double *udd,
                    const double *p, double *out)
{
    double M[NQ * NQ];
    factor_t F;
    lower_jets_t L;
    k_mass_matrix(q, p, M);
    if (factor(M, &F)) return -1;
    jets_lower(q, qd, u, ud, p, M, &F, &L);
    memcpy(out, L.qdd, NQ * sizeof(double));
    memcpy(out + NQ, L.qddd, NQ * sizeof(double));
    jets_top(q, qd, u, ud, udd, p, M, &F, &L, out + 2 * NQ);
    return 0;
}

#if EXTENDED
/* Drift and decoupling matrix of the extended system (extension.input_coefficients):
 * out = y^(1..4) at w = 0 (4 x 3, row-major) followed by D (3 x 3, row-major).
 *
 * The extended system's input jets are u = (z_1, z_2, w_3), u' = (z_3, z_4, 0) and
 * u'' = (w_1, w_2, 0), and y'''' is affine in w: D's column j is y''''(e_j) - y''''(0). w_1 and
 * w_2 enter through u'' alone, so their columns reuse the drift's q'' and q''' (the same
 * numbers, not computed again); w_3 changes u and every jet. */
int extended_coefficients(const double *x, const double *z, const double *p, double *out)
{
    double M[NQ * NQ], qdddd[NQ];
    const double *q = x, *qd = x + NQ;
    double u[3] = {z[0], z[1], 0.0}, ud[3] = {z[2], z[3], 0.0}, udd[3] = {0.0, 0.0, 0.0};
    factor_t F;
    lower_jets_t drift, with_w3;
    k_mass_matrix(q, p, M);
    if (factor(M, &F)) return -1;
    jets_lower(q, qd, u, ud, p, M, &F, &drift);
    jets_top(q, qd, u, ud, udd, p, M, &F, &drift, qdddd);
    for (int i = 0; i < 3; ++i) {
        out[i] = qd[i];
        out[3 + i] = drift.qdd[i];
        out[6 + i] = drift.qddd[i];
        out[9 + i] = qdddd[i];
    }
    for (int j = 0; j < 2; ++j) {
        udd[j] = 1.0;
        jets_top(q, qd, u, ud, udd, p, M, &F, &drift, qdddd);
        udd[j] = 0.0;
        for (int i = 0; i < 3; ++i) out[12 + i * 3 + j] = qdddd[i] - out[9 + i];
    }
    u[2] = 1.0;
    jets_lower(q, qd, u, ud, p, M, &F, &with_w3);
    jets_top(q, qd, u, ud, udd, p, M, &F, &with_w3, qdddd);
    for (int i = 0; i < 3; ++i) out[12 + i * 3 + 2] = qdddd[i] - out[9 + i];
    return 0;
}
#endif
