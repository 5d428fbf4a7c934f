/* The group of a system (templates/c/kernels/group_se2.h): SE(2), the rigid motions of
 * the plane.  Static C99, inlined verbatim into every generated c_<name>.c of an SE(2)
 * system by templates/c/system.c.jinja, before kernels/lie_series.h
 * (grp_factor_tangent and the dexp^{-1} of RKMK, from grp_bracket); the including
 * file provides <math.h> and <string.h>.  Its Python twin is sasaki.group.SE2, which
 * delegates to sasaki/se2.py (the formulas and their sources are stated there).
 *
 * The same GRP_* sizes, grp_* functions and types as kernels/group_so3.h (whose
 * header comment lists them).  An element is the 3 x 3 homogeneous matrix
 * g = [[R, p], [0, 1]], row-major (9 entries), R the rotation by theta; an algebra
 * element is the body twist x = (omega, v_x, v_y), rotation first,
 * hat(x) = [[omega K, v], [0, 0]], K = [[0, -1], [1, 0]].  With t = |omega|,
 * perp(v) = -K v = (v_y, -v_x):
 *   exp(x)     = [[R(omega), V(omega) v], [0, 1]],  V = s1 I + omega s2 K
 *   log(g)     = (omega, V^{-1} p), omega = atan2((R10 - R01)/2, (R00 + R11)/2)
 *   V^{-1}     = (omega/2) cot(omega/2) I - (omega/2) K
 *   Ad_g       = [[1, 0], [perp(p), R]]
 *   J_l(x)     = [[1, 0], [W(omega) perp(v), V(omega)]],  W = s2 I + omega s3 K
 *   J_l(x)^-1  = [[1, 0], [-V^{-1} W perp(v), V^{-1}]],  J_r(x) = J_l(-x)
 * s1 = sin t / t, s2 = (1 - cos t)/t^2, s3 = (t - sin t)/t^3.  Every matrix is
 * row-major. */

#define GRP_DIM 3
#define GRP_NMAT 9

/* s1, s2 (no cancellation: s2 = (sin(t/2)/(t/2))^2 / 2) and s3, the sum
 * sum_k (-t2)^k / (2k+3)!, k = 0..7, below t2 = 0.25 (truncation < 0.25^8 / 19! < 2e-22) */
static void se2_coeffs(double w, double* s1, double* s2, double* s3)
{
    const double t = fabs(w), t2 = w * w;
    if (t == 0.0) {
        *s1 = 1.0;
        *s2 = 0.5;
        *s3 = 1.0 / 6.0;
        return;
    }
    const double sh = sin(0.5 * t) / (0.5 * t);
    *s1 = sin(t) / t;
    *s2 = 0.5 * sh * sh;
    if (t2 < 0.25) {
        double r = 1.0;
        for (int k = 7; k >= 1; --k)
            r = 1.0 - t2 * r / ((2.0 * k + 2.0) * (2.0 * k + 3.0));
        *s3 = r / 6.0;
    } else {
        *s3 = (t - sin(t)) / (t2 * t);
    }
}

/* (w/2) cot(w/2): 1 - h^2/3 - h^4/45 below |h| = 1e-3 (truncation < 2h^6/945 < 3e-21) */
static double se2_half_cot(double w)
{
    const double h = 0.5 * w;
    if (fabs(h) < 1e-3)
        return 1.0 - h * h / 3.0 - h * h * h * h / 45.0;
    return h * cos(h) / sin(h);
}

/* J_l(w, v) (inverse = 0) or J_l(w, v)^{-1} (inverse = 1), 3 x 3 */
static void se2_jl(double w, const double* v, int inverse, double* Jm)
{
    double s1, s2, s3;
    se2_coeffs(w, &s1, &s2, &s3);
    const double px = v[1], py = -v[0];           /* perp(v) */
    double cx = s2 * px - w * s3 * py, cy = s2 * py + w * s3 * px; /* W perp(v) */
    double a = s1, b = w * s2;                    /* V = a I + b K */
    if (inverse) {
        a = se2_half_cot(w);
        b = -0.5 * w;                             /* V^{-1} */
        const double ex = a * cx - b * cy, ey = a * cy + b * cx;
        cx = -ex;
        cy = -ey;
    }
    Jm[0] = 1.0;
    Jm[1] = 0.0;
    Jm[2] = 0.0;
    Jm[3] = cx;
    Jm[4] = a;
    Jm[5] = -b;
    Jm[6] = cy;
    Jm[7] = b;
    Jm[8] = a;
}

/* C = A B of two poses (the bottom rows [0 0 1]); C may not alias A or B */
static void grp_mul(const double* A, const double* B, double* C)
{
    for (int i = 0; i < 2; ++i) {
        for (int k = 0; k < 3; ++k)
            C[3 * i + k] = A[3 * i] * B[k] + A[3 * i + 1] * B[3 + k];
        C[3 * i + 2] += A[3 * i + 2];
    }
    C[6] = C[7] = 0.0;
    C[8] = 1.0;
}

/* ------------------------------------------------------------------------
 * The group seam (kernels/group_so3.h's header comment)
 * ------------------------------------------------------------------------ */

static void grp_exp(const double* a, double* E)
{
    double s1, s2, s3;
    se2_coeffs(a[0], &s1, &s2, &s3);
    const double c = cos(a[0]), s = sin(a[0]), b = a[0] * s2;
    E[0] = c;
    E[1] = -s;
    E[2] = s1 * a[1] - b * a[2];
    E[3] = s;
    E[4] = c;
    E[5] = s1 * a[2] + b * a[1];
    E[6] = E[7] = 0.0;
    E[8] = 1.0;
}

static void grp_log(const double* Q, double* x)
{
    const double w = atan2(0.5 * (Q[3] - Q[1]), 0.5 * (Q[0] + Q[4]));
    const double a = se2_half_cot(w), b = 0.5 * w;
    x[0] = w;
    x[1] = a * Q[2] + b * Q[5];
    x[2] = a * Q[5] - b * Q[2];
}

/* Q = A^{-1} B = [[Ra^T Rb, Ra^T (pb - pa)], [0, 1]] */
static void grp_between(const double* A, const double* B, double* Q)
{
    for (int a = 0; a < 2; ++a) {
        for (int b = 0; b < 2; ++b)
            Q[3 * a + b] = A[a] * B[b] + A[3 + a] * B[3 + b];
        Q[3 * a + 2] = A[a] * (B[2] - A[2]) + A[3 + a] * (B[5] - A[5]);
    }
    Q[6] = Q[7] = 0.0;
    Q[8] = 1.0;
}

/* out = g exp(a); out may not alias g */
static void grp_rmul_exp(const double* g, const double* a, double* out)
{
    double E[9];
    grp_exp(a, E);
    grp_mul(g, E, out);
}

/* Ad_Q = [[1, 0], [perp(p), R]] */
static void grp_adjoint(const double* Q, double* Ad)
{
    Ad[0] = 1.0;
    Ad[1] = 0.0;
    Ad[2] = 0.0;
    Ad[3] = Q[5];
    Ad[4] = Q[0];
    Ad[5] = Q[1];
    Ad[6] = -Q[2];
    Ad[7] = Q[3];
    Ad[8] = Q[4];
}

/* J_r(x)^{-1} = J_l(-x)^{-1} */
static void grp_jr_inv(const double* x, double* Jm)
{
    const double v[2] = {-x[1], -x[2]};
    se2_jl(-x[0], v, 1, Jm);
}

static void grp_jl_inv(const double* x, double* Jm)
{
    se2_jl(x[0], x + 1, 1, Jm);
}

/* the rotation block one Newton-Schulz step, R <- R (3 I - R^T R)/2, the translation
 * kept, the bottom row reset to [0 0 1] */
static void grp_reorthonormalise(double* g)
{
    double M[4], Rn[4];
    for (int i = 0; i < 2; ++i)
        for (int k = 0; k < 2; ++k)
            M[2 * i + k] = -0.5 * (g[i] * g[k] + g[3 + i] * g[3 + k]);
    M[0] += 1.5;
    M[3] += 1.5;
    for (int i = 0; i < 2; ++i)
        for (int k = 0; k < 2; ++k)
            Rn[2 * i + k] = g[3 * i] * M[k] + g[3 * i + 1] * M[2 + k];
    g[0] = Rn[0];
    g[1] = Rn[1];
    g[3] = Rn[2];
    g[4] = Rn[3];
    g[6] = g[7] = 0.0;
    g[8] = 1.0;
}

/* ------------------------------------------------------------------------
 * The step primitives of the integrators (kernels/group_so3.h's header comment);
 * grp_factor_tangent and the dexp^{-1} of RKMK are kernels/lie_series.h's
 * ------------------------------------------------------------------------ */

typedef struct {
    double E[9];  /* exp(a) */
    double Ad[9]; /* Ad_{exp(a)}^{-1} = [[1, 0], [perp(-R^T p), R^T]], with tangent */
    double Jr[9]; /* J_r(a) = J_l(-a), with tangent */
} grp_factor;

static void grp_factor_exp(const double* a, int tangent, grp_factor* f)
{
    grp_exp(a, f->E);
    if (!tangent)
        return;
    const double* E = f->E;
    /* q = -R^T p */
    const double qx = -(E[0] * E[2] + E[3] * E[5]), qy = -(E[1] * E[2] + E[4] * E[5]);
    f->Ad[0] = 1.0;
    f->Ad[1] = 0.0;
    f->Ad[2] = 0.0;
    f->Ad[3] = qy;
    f->Ad[4] = E[0];
    f->Ad[5] = E[3];
    f->Ad[6] = -qx;
    f->Ad[7] = E[1];
    f->Ad[8] = E[4];
    const double v[2] = {-a[1], -a[2]};
    se2_jl(-a[0], v, 0, f->Jr);
}

/* out = [x, y] = (0, perp(v_x) omega_y + omega_x K v_y), the bracket of se(2) */
static void grp_bracket(const double* x, const double* y, double* out)
{
    out[0] = 0.0;
    out[1] = x[2] * y[0] - x[0] * y[2];
    out[2] = x[0] * y[1] - x[1] * y[0];
}
