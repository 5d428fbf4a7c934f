/* The group of a system (templates/c/kernels/group_se3.h): SE(3), the rigid motions.
 * Static C99, inlined verbatim into every generated c_<name>.c of an SE(3) system by
 * templates/c/system.c.jinja, after the SO(3) primitives of kernels/so3.h and before
 * kernels/lie_series.h (grp_factor_tangent and the dexp^{-1} of RKMK, from
 * grp_bracket); the including file provides <math.h> and <string.h>.  Its Python twin
 * is sasaki.group.SE3, which delegates to sasaki/se3.py (the formulas and their
 * sources are stated there).
 *
 * The same GRP_* sizes, grp_* functions and types as kernels/group_so3.h (whose
 * header comment lists them).  An element is the 4 x 4 homogeneous matrix
 * g = [[R, p], [0, 1]], row-major (16 entries); an algebra element is the body
 * twist x = (omega, v), rotation first, hat(x) = [[hat(omega), v], [0, 0]].  With
 * t = |omega|, W = hat(omega), V = hat(v):
 *   exp(x)     = [[exp(W), J_l(omega) v], [0, 1]]
 *   log(g)     = (omega, J_l(omega)^{-1} p), omega = so3_log(R) (its near-pi branch)
 *   Ad_g       = [[R, 0], [hat(p) R, R]]
 *   J_l(x)     = [[J_l(omega), 0], [Q(omega, v), J_l(omega)]],  J_r(x) = J_l(-x)
 *   J_l(x)^-1  = [[A, 0], [-A Q A, A]],  A = J_l(omega)^{-1}
 *   Q          = V/2 + c1 (W V + V W + W V W) + c2 (W W V + V W W - 3 W V W)
 *                    + c3 (W V W W + W W V W)
 * c1 = (t - sin t)/t^3, c2 = -q2, c3 = -(q2 - 3 q3)/2, q2 = (1 - t^2/2 - cos t)/t^4,
 * q3 = (t - sin t - t^3/6)/t^5; below t = 1.5 q2 and q3 are their Taylor series
 * (se3_q_coeffs).  Every matrix is row-major. */

#define GRP_DIM 6
#define GRP_NMAT 16

/* q2 = -sum_k (-t2)^k / (2k+4)!, q3 = -sum_k (-t2)^k / (2k+5)!, k = 0..11 below
 * t2 = 2.25 (truncation < 2.25^12 / 28! < 2e-25); the closed forms above it */
static void se3_q_coeffs(double t2, double* q2, double* q3)
{
    if (t2 < 2.25) {
        double a = 1.0, b = 1.0;
        for (int k = 11; k >= 1; --k) {
            a = 1.0 - t2 * a / ((2.0 * k + 3.0) * (2.0 * k + 4.0));
            b = 1.0 - t2 * b / ((2.0 * k + 4.0) * (2.0 * k + 5.0));
        }
        *q2 = -a / 24.0;
        *q3 = -b / 120.0;
        return;
    }
    const double t = sqrt(t2);
    *q2 = (1.0 - 0.5 * t2 - cos(t)) / (t2 * t2);
    *q3 = (t - sin(t) - t2 * t / 6.0) / (t2 * t2 * t);
}

/* hat(a) into H, 3 x 3 */
static void se3_hat3(const double* a, double* H)
{
    H[0] = 0.0;
    H[1] = -a[2];
    H[2] = a[1];
    H[3] = a[2];
    H[4] = 0.0;
    H[5] = -a[0];
    H[6] = -a[1];
    H[7] = a[0];
    H[8] = 0.0;
}

/* Q(omega, v) of the header, 3 x 3 */
static void se3_q_block(const double* w, const double* v, double* Q)
{
    const double t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    double s1, s2, c1, q2, q3;
    so3_coeffs(w, &s1, &s2, &c1);
    se3_q_coeffs(t2, &q2, &q3);
    const double c2 = -q2, c3 = -0.5 * (q2 - 3.0 * q3);
    double W[9], V[9], WV[9], VW[9], WVW[9], WWV[9], VWW[9], WVWW[9], WWVW[9];
    se3_hat3(w, W);
    se3_hat3(v, V);
    so3_mul(W, V, WV);
    so3_mul(V, W, VW);
    so3_mul(WV, W, WVW);
    so3_mul(W, WV, WWV);
    so3_mul(VW, W, VWW);
    so3_mul(WVW, W, WVWW);
    so3_mul(W, WVW, WWVW);
    for (int i = 0; i < 9; ++i)
        Q[i] = 0.5 * V[i] + c1 * (WV[i] + VW[i] + WVW[i])
             + c2 * (WWV[i] + VWW[i] - 3.0 * WVW[i]) + c3 * (WVWW[i] + WWVW[i]);
}

/* the 6 x 6 [[A, 0], [B, A]] of 3 x 3 blocks */
static void se3_lower(const double* A, const double* B, double* M)
{
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) {
            M[6 * i + k] = A[3 * i + k];
            M[6 * i + 3 + k] = 0.0;
            M[6 * (3 + i) + k] = B[3 * i + k];
            M[6 * (3 + i) + 3 + k] = A[3 * i + k];
        }
}

/* [[R, p], [0, 1]] into g, 4 x 4 */
static void se3_pose(const double* R, const double* p, double* g)
{
    for (int i = 0; i < 3; ++i) {
        for (int k = 0; k < 3; ++k)
            g[4 * i + k] = R[3 * i + k];
        g[4 * i + 3] = p[i];
    }
    g[12] = g[13] = g[14] = 0.0;
    g[15] = 1.0;
}

/* the rotation block of a pose, 3 x 3 */
static void se3_rot(const double* g, double* R)
{
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            R[3 * i + k] = g[4 * i + k];
}

/* y = M x, 3 x 3 */
static void se3_mv3(const double* M, const double* x, double* y)
{
    for (int i = 0; i < 3; ++i)
        y[i] = M[3 * i] * x[0] + M[3 * i + 1] * x[1] + M[3 * i + 2] * x[2];
}

/* J_l(omega) = I + s2 W + s3 W^2 = J_r(-omega), 3 x 3 */
static void se3_jl3(const double* w, double s2, double s3, double* Jl)
{
    const double m[3] = {-w[0], -w[1], -w[2]};
    so3_jr(m, s2, s3, Jl);
}

/* E = exp(a); Jl = J_l(omega) if wanted (NULL: not), coefficients shared */
static void se3_exp_jl(const double* a, double* E, double* Jl)
{
    double s1, s2, s3, R[9], J[9], p[3];
    so3_coeffs(a, &s1, &s2, &s3);
    so3_exp(a, s1, s2, R);
    se3_jl3(a, s2, s3, J);
    se3_mv3(J, a + 3, p);
    se3_pose(R, p, E);
    if (Jl)
        memcpy(Jl, J, sizeof J);
}

/* C = A B of two poses (the bottom rows [0 0 0 1]); C may not alias A or B */
static void grp_mul(const double* A, const double* B, double* C)
{
    for (int i = 0; i < 3; ++i) {
        for (int k = 0; k < 4; ++k)
            C[4 * i + k] = A[4 * i] * B[k] + A[4 * i + 1] * B[4 + k] + A[4 * i + 2] * B[8 + k];
        C[4 * i + 3] += A[4 * i + 3];
    }
    C[12] = C[13] = C[14] = 0.0;
    C[15] = 1.0;
}

/* ------------------------------------------------------------------------
 * The group seam (kernels/group_so3.h's header comment)
 * ------------------------------------------------------------------------ */

static void grp_exp(const double* a, double* E)
{
    se3_exp_jl(a, E, 0);
}

static void grp_log(const double* Q, double* x)
{
    double R[9], A[9];
    const double p[3] = {Q[3], Q[7], Q[11]};
    se3_rot(Q, R);
    so3_log(R, x);
    so3_jinv(x, -1.0, A);
    se3_mv3(A, p, x + 3);
}

/* Q = A^{-1} B = [[Ra^T Rb, Ra^T (pb - pa)], [0, 1]] */
static void grp_between(const double* A, const double* B, double* Q)
{
    for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b)
            Q[4 * a + b] = A[a] * B[b] + A[4 + a] * B[4 + b] + A[8 + a] * B[8 + b];
        Q[4 * a + 3] = A[a] * (B[3] - A[3]) + A[4 + a] * (B[7] - A[7])
                     + A[8 + a] * (B[11] - A[11]);
    }
    Q[12] = Q[13] = Q[14] = 0.0;
    Q[15] = 1.0;
}

/* out = g exp(a); out may not alias g */
static void grp_rmul_exp(const double* g, const double* a, double* out)
{
    double E[16];
    grp_exp(a, E);
    grp_mul(g, E, out);
}

/* Ad_Q = [[R, 0], [hat(p) R, R]] */
static void grp_adjoint(const double* Q, double* Ad)
{
    double R[9], P[9], PR[9];
    const double p[3] = {Q[3], Q[7], Q[11]};
    se3_rot(Q, R);
    se3_hat3(p, P);
    so3_mul(P, R, PR);
    se3_lower(R, PR, Ad);
}

/* J_l(w, v)^{-1} = [[A, 0], [-A Q A, A]] with A = so3_jinv(w, sign) (sign -1: J_l(w)^{-1}) */
static void se3_jinv(const double* w, const double* v, double sign, double* Jm)
{
    double A[9], Q[9], AQ[9], B[9];
    so3_jinv(w, sign, A);
    se3_q_block(w, v, Q);
    so3_mul(A, Q, AQ);
    so3_mul(AQ, A, B);
    for (int i = 0; i < 9; ++i)
        B[i] = -B[i];
    se3_lower(A, B, Jm);
}

/* J_r(x)^{-1} = J_l(-x)^{-1}: A = J_l(-omega)^{-1} = J_r(omega)^{-1} */
static void grp_jr_inv(const double* x, double* Jm)
{
    const double w[3] = {-x[0], -x[1], -x[2]}, v[3] = {-x[3], -x[4], -x[5]};
    se3_jinv(w, v, -1.0, Jm);
}

static void grp_jl_inv(const double* x, double* Jm)
{
    se3_jinv(x, x + 3, -1.0, Jm);
}

/* the rotation block one Newton-Schulz step (so3_reorthonormalise), the translation
 * kept, the bottom row reset to [0 0 0 1] */
static void grp_reorthonormalise(double* g)
{
    double R[9];
    se3_rot(g, R);
    so3_reorthonormalise(R);
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            g[4 * i + k] = R[3 * i + k];
    g[12] = g[13] = g[14] = 0.0;
    g[15] = 1.0;
}

/* ------------------------------------------------------------------------
 * The step primitives of the integrators (kernels/group_so3.h's header comment);
 * grp_factor_tangent and the dexp^{-1} of RKMK are kernels/lie_series.h's
 * ------------------------------------------------------------------------ */

typedef struct {
    double E[16];  /* exp(a) */
    double Ad[36]; /* Ad_{exp(a)}^{-1} = Ad_{exp(-a)}, with tangent */
    double Jr[36]; /* J_r(a), with tangent */
} grp_factor;

/* E = exp(a); with tangent Ad_{E^{-1}} = [[R^T, 0], [-R^T hat(p), R^T]] and
 * J_r(a) = J_l(-a) = [[J_r(omega), 0], [Q(-omega, -v), J_r(omega)]] */
static void grp_factor_exp(const double* a, int tangent, grp_factor* f)
{
    double Jl[9];
    se3_exp_jl(a, f->E, Jl);
    if (!tangent)
        return;
    double Rt[9], P[9], B[9], Jr[9], Q[9];
    const double p[3] = {f->E[3], f->E[7], f->E[11]};
    const double w[3] = {-a[0], -a[1], -a[2]}, v[3] = {-a[3], -a[4], -a[5]};
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            Rt[3 * i + k] = f->E[4 * k + i];
    se3_hat3(p, P);
    so3_mul(Rt, P, B);
    for (int i = 0; i < 9; ++i)
        B[i] = -B[i];
    se3_lower(Rt, B, f->Ad);
    for (int i = 0; i < 3; ++i) /* J_r(omega) = J_l(omega)^T */
        for (int k = 0; k < 3; ++k)
            Jr[3 * i + k] = Jl[3 * k + i];
    se3_q_block(w, v, Q);
    se3_lower(Jr, Q, f->Jr);
}

/* ad_x = [[hat(omega), 0], [hat(v), hat(omega)]], block lower triangular
 * (kernels/lie_series.h's GRP_AD_LOWER); the values of lie_ad's brackets [x, e_m] */
#define GRP_AD_LOWER 3
static void grp_ad(const double* x, double* M)
{
    double W[9], V[9];
    se3_hat3(x, W);
    se3_hat3(x + 3, V);
    se3_lower(W, V, M);
}

/* out = [x, y] = (wx x wy, vx x wy + wx x vy), the bracket of se(3) */
static void grp_bracket(const double* x, const double* y, double* out)
{
    out[0] = x[1] * y[2] - x[2] * y[1];
    out[1] = x[2] * y[0] - x[0] * y[2];
    out[2] = x[0] * y[1] - x[1] * y[0];
    out[3] = x[4] * y[2] - x[5] * y[1] + x[1] * y[5] - x[2] * y[4];
    out[4] = x[5] * y[0] - x[3] * y[2] + x[2] * y[3] - x[0] * y[5];
    out[5] = x[3] * y[1] - x[4] * y[0] + x[0] * y[4] - x[1] * y[3];
}
