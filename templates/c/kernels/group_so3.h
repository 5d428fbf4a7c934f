/* The group of a system (templates/c/kernels/group_so3.h): SO(3).
 * Static C99, inlined verbatim into every generated c_<name>.c of an SO(3) system by
 * templates/c/system.c.jinja ahead of the other kernels (after the block of
 * templates/c/kernel_constants.c.jinja and the SO(3) primitives of kernels/so3.h);
 * the including file provides <math.h> and <string.h>.  Its Python twin is
 * sasaki.group.SO3, which delegates to sasaki/so3.py.
 *
 * The group seam: one element g of the group, stored as GRP_NMAT row-major entries
 * (at the start of the state for kernels/shoot.h; at ROT_OFF[r] for each group field
 * of the integrators), and its algebra, GRP_DIM coordinates (the hat map of
 * sasaki.layouts).  Another group is another header defining the same GRP_* sizes,
 * grp_* functions and the types grp_factor and grp_dexpinv_w (kernels/group_se3.h,
 * kernels/group_se2.h; docs/architecture.md, "A new group").
 *
 * What kernels/shoot.h calls:
 *   grp_exp(a, E)           E = exp(a)
 *   grp_log(Q, x)           x = log(Q), principal
 *   grp_between(A, B, Q)    Q = A^{-1} B
 *   grp_rmul_exp(g, a, out) out = g exp(a)  (the node update of sh_apply)
 *   grp_adjoint(Q, Ad)      Ad = Ad_Q, GRP_DIM x GRP_DIM: exp(Ad_Q a) = Q exp(a) Q^{-1}
 *   grp_jr_inv(x, Jm)       J_r(x)^{-1}: d log(A exp(t)) = J_r^{-1}(log A) t
 *   grp_jl_inv(x, Jm)       J_l(x)^{-1}: d log(exp(t) A) = J_l^{-1}(log A) t
 *   grp_reorthonormalise(g) one Newton-Schulz step back onto the group, in place
 * What the integrators (kernels/cf4.h, kernels/rkmk.h) step each group field with:
 *   grp_mul(A, B, C)                    C = A B (C may not alias A or B)
 *   grp_factor_exp(a, tangent, f)       f->E = exp(a); with tangent != 0 also what
 *                                       grp_factor_tangent needs (J_r(a))
 *   grp_factor_tangent(f, th, da, nc, out)
 *                                       the trivialised tangent through g -> g exp(a):
 *                                       out = Ad_{exp(a)}^{-1} th + J_r(a) da, for nc
 *                                       columns (th, da, out: GRP_DIM rows of stride nc)
 *   grp_dexpinv(u, w, tangent, K, ws)   K = dexp_{-u}^{-1}(w) = J_r(u)^{-1} w (RKMK's
 *                                       u' of g exp(u(t)), gdot = g hat(w))
 *   grp_dexpinv_jac(u, w, ws)           after grp_dexpinv with tangent: the Jacobians
 *                                       of K in w and in u
 *   grp_dexpinv_tangent(ws, du, dw)     dw <- dK = (dK/dw) dw + (dK/du) du, in place
 * On SO(3) every one of them is the closed form (the formulas of kernels/rkmk.h).
 * Every matrix is row-major. */

/* the algebra's dimension and the entries of a group element's matrix */
#define GRP_DIM 3
#define GRP_NMAT 9

/* ------------------------------------------------------------------------
 * The group seam (the header comment): what kernels/shoot.h calls
 * ------------------------------------------------------------------------ */

static void grp_exp(const double* a, double* E)
{
    double s1, s2;
    so3_coeffs(a, &s1, &s2, 0);
    so3_exp(a, s1, s2, E);
}

static void grp_log(const double* Q, double* x)
{
    so3_log(Q, x);
}

/* Q = A^T B, Q[3a+b] = A[a] B[b] + A[3+a] B[3+b] + A[6+a] B[6+b] */
static void grp_between(const double* A, const double* B, double* Q)
{
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
            Q[3 * a + b] = A[a] * B[b] + A[3 + a] * B[3 + b] + A[6 + a] * B[6 + b];
}

/* out = g exp(a); out may not alias g */
static void grp_rmul_exp(const double* g, const double* a, double* out)
{
    double E[9];
    grp_exp(a, E);
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            out[3 * r + k] = g[3 * r] * E[k] + g[3 * r + 1] * E[3 + k] + g[3 * r + 2] * E[6 + k];
}

/* Ad_Q = Q on so(3) ~ R^3 (hat(Q a) = Q hat(a) Q^T) */
static void grp_adjoint(const double* Q, double* Ad)
{
    memcpy(Ad, Q, sizeof(double) * 9);
}

static void grp_jr_inv(const double* x, double* Jm)
{
    so3_jinv(x, 1.0, Jm);
}

static void grp_jl_inv(const double* x, double* Jm)
{
    so3_jinv(x, -1.0, Jm);
}

static void grp_reorthonormalise(double* g)
{
    so3_reorthonormalise(g);
}


/* ------------------------------------------------------------------------
 * The step primitives of the integrators (the header comment): on SO(3) the
 * closed forms, E^T for Ad_{exp(a)}^{-1} and the J_r(u)^{-1} of kernels/rkmk.h
 * ------------------------------------------------------------------------ */

typedef struct {
    double E[9];  /* exp(a) */
    double Jr[9]; /* J_r(a), with tangent */
} grp_factor;

static void grp_mul(const double* A, const double* B, double* C)
{
    so3_mul(A, B, C);
}

static void grp_factor_exp(const double* a, int tangent, grp_factor* f)
{
    double s1, s2, s3;
    so3_coeffs(a, &s1, &s2, tangent ? &s3 : 0);
    so3_exp(a, s1, s2, f->E);
    if (tangent)
        so3_jr(a, s2, s3, f->Jr);
}

/* out = E^T th + Jr da (Ad_E = E on so(3)) */
static void grp_factor_tangent(const grp_factor* f, const double* th, const double* da, int nc,
                               double* out)
{
    const double* E = f->E;
    const double* Jr = f->Jr;
    for (int q = 0; q < 3; ++q)
        for (int col = 0; col < nc; ++col)
            out[q * nc + col] = E[q] * th[col] + E[3 + q] * th[nc + col]
                              + E[6 + q] * th[2 * nc + col]
                              + Jr[3 * q] * da[col] + Jr[3 * q + 1] * da[nc + col]
                              + Jr[3 * q + 2] * da[2 * nc + col];
}

/* d(s) of J_r(u)^{-1} alone (the plain step): for s < 1e-2, the stage increments of any reasonable
 * step, 6 terms already truncate below 1e-19 */
static double so3_jrinv_d0(double s)
{
    const int top = s < 1e-2 ? 5 : 11;
    if (s < 1.0) {
        double p = SO3_JRINV_D[top];
        for (int k = top - 1; k >= 0; --k)
            p = SO3_JRINV_D[k] + s * p;
        return p;
    }
    const double t = sqrt(s);
    return 1.0 / s - sin(t) / (1.0 - cos(t)) / (2.0 * t);
}

typedef struct {
    double d, dd; /* d(s) and d'(s) of J_r(u)^{-1}, s = |u|^2 */
    double Ji[9]; /* J_r(u)^{-1} */
    double D[9];  /* d/du [J_r(u)^{-1} w] */
} grp_dexpinv_w;

/* K = w + (u x w)/2 + d (u x (u x w)) */
static void grp_dexpinv(const double* u, const double* w, int tangent, double* K,
                        grp_dexpinv_w* ws)
{
    const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    double d, dd = 0.0;
    if (tangent)
        so3_jrinv_d(uu, &d, &dd);
    else
        d = so3_jrinv_d0(uu);
    const double w1[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                          u[0] * w[1] - u[1] * w[0]};
    const double w2[3] = {u[1] * w1[2] - u[2] * w1[1], u[2] * w1[0] - u[0] * w1[2],
                          u[0] * w1[1] - u[1] * w1[0]};
    for (int q = 0; q < 3; ++q)
        K[q] = w[q] + 0.5 * w1[q] + d * w2[q];
    ws->d = d;
    ws->dd = dd;
}

/* Ji and D of kernels/rkmk.h's header */
static void grp_dexpinv_jac(const double* u, const double* w, grp_dexpinv_w* ws)
{
    const double d = ws->d, dd = ws->dd;
    const double uw = u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
    const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    double w2[3];
    double* Ji = ws->Ji;
    double* D = ws->D;
    for (int q = 0; q < 3; ++q)
        w2[q] = u[q] * uw - w[q] * uu; /* u x (u x w) */
    /* Ji = J_r(u)^{-1} = I + hat(u)/2 + d (u u^T - |u|^2 I) */
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            Ji[3 * i + k] = (i == k ? 1.0 - d * uu : 0.0) + d * u[i] * u[k];
    Ji[1] -= 0.5 * u[2];
    Ji[2] += 0.5 * u[1];
    Ji[3] += 0.5 * u[2];
    Ji[5] -= 0.5 * u[0];
    Ji[6] -= 0.5 * u[1];
    Ji[7] += 0.5 * u[0];
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            D[3 * i + k] = (i == k ? d * uw : 0.0) + d * (u[i] * w[k] - 2.0 * w[i] * u[k])
                         + 2.0 * dd * w2[i] * u[k];
    D[1] += 0.5 * w[2];
    D[2] -= 0.5 * w[1];
    D[3] -= 0.5 * w[2];
    D[5] += 0.5 * w[0];
    D[6] += 0.5 * w[1];
    D[7] -= 0.5 * w[0];
}

static void grp_dexpinv_tangent(const grp_dexpinv_w* ws, const double* du, double* dw)
{
    const double* Ji = ws->Ji;
    const double* D = ws->D;
    const double o0 = dw[0], o1 = dw[1], o2 = dw[2];
    for (int q = 0; q < 3; ++q)
        dw[q] = Ji[3 * q] * o0 + Ji[3 * q + 1] * o1 + Ji[3 * q + 2] * o2
              + D[3 * q] * du[0] + D[3 * q + 1] * du[1] + D[3 * q + 2] * du[2];
}
