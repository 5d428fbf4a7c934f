/* The step primitives of a group without a closed-form dexp^{-1}
 * (templates/c/kernels/lie_series.h): static C99, inlined verbatim by
 * templates/c/system.c.jinja after the group header (kernels/group_se3.h,
 * kernels/group_se2.h), from what it defines: GRP_DIM, grp_factor (E, Ad, Jr) and
 * grp_bracket(x, y, out), out = [x, y].  Dense GRP_DIM x GRP_DIM algebra; the names
 * are those of kernels/group_so3.h's header comment.
 *
 * RKMK's u' = dexp_{-u}^{-1}(w) = J_r(u)^{-1} w is the Bernoulli series
 *   K = sum_k B_k/k! ad_{-u}^k w
 *     = w + [u, w]/2 + ad_u^2 w/12 - ad_u^4 w/720 + ad_u^6 w/30240 - ad_u^8 w/1209600,
 * truncated after ad_u^8.  Munthe-Kaas ("High order Runge-Kutta methods on
 * manifolds", Appl. Numer. Math. 29, 1999): with u = O(h), truncating after
 * ad_u^(p-2) keeps the order p of the tableau; ad_u^8 keeps order 10, more than
 * DOP853's 8 (tests/test_lie_integrate.py fits the order), and its tangent is the
 * exact derivative of this truncated map, so the sensitivities are those of the
 * discrete step.  No closed form is used: on SE(3) J_r(u)^{-1} has one
 * (kernels/group_se3.h's grp_jr_inv, for the shooting residual), but not its
 * derivative in u in any short form.
 *
 * Tangent of the series: with z_k = ad_u^k w and y_j = sum_{k > j} beta_k z_{k-1-j},
 *   dK = (sum_k beta_k ad_u^k) dw - sum_j ad_u^j ad_{y_j} du,
 * both matrices summed by Horner in ad_u.
 *
 * A group header may define GRP_AD_LOWER = L: every ad_x is block lower triangular,
 * zero in rows < L and columns >= L (SE(3): ad_(omega, v) = [[hat(omega), 0],
 * [hat(v), hat(omega)]], L = 3), and so is every product and sum of them, which are
 * all the matrices of these Horner sums; it then also defines grp_ad(x, M), ad_x
 * directly.  lie_horner skips the terms of the zero blocks, in the dense order of
 * the others (the same sums of the same nonzero products: the same values, a zero
 * block's entries 0.0 in place of a sum of signed zeros). */

/* beta_k = B_k (-1)^k / k!, k = 0..8 */
static const double LIE_BETA[9] = {1.0, 0.5, 1.0 / 12.0, 0.0, -1.0 / 720.0, 0.0,
                                   1.0 / 30240.0, 0.0, -1.0 / 1209600.0};
#define LIE_TOP 8

/* out = Ad th + Jr da for nc columns (rows of stride nc) */
static void grp_factor_tangent(const grp_factor* f, const double* th, const double* da, int nc,
                               double* out)
{
    for (int q = 0; q < GRP_DIM; ++q)
        for (int col = 0; col < nc; ++col) {
            double acc = 0.0;
            for (int k = 0; k < GRP_DIM; ++k)
                acc += f->Ad[GRP_DIM * q + k] * th[k * nc + col];
            for (int k = 0; k < GRP_DIM; ++k)
                acc += f->Jr[GRP_DIM * q + k] * da[k * nc + col];
            out[q * nc + col] = acc;
        }
}

typedef struct {
    double z[LIE_TOP + 1][GRP_DIM]; /* z_k = ad_u^k w */
    double Ji[GRP_DIM * GRP_DIM];   /* dK/dw */
    double D[GRP_DIM * GRP_DIM];    /* dK/du */
} grp_dexpinv_w;

/* M = ad_x, column m the bracket [x, e_m] (grp_ad where the group defines it) */
static void lie_ad(const double* x, double* M)
{
#ifdef GRP_AD_LOWER
    grp_ad(x, M);
#else
    for (int m = 0; m < GRP_DIM; ++m) {
        double e[GRP_DIM], col[GRP_DIM];
        for (int q = 0; q < GRP_DIM; ++q)
            e[q] = q == m ? 1.0 : 0.0;
        grp_bracket(x, e, col);
        for (int q = 0; q < GRP_DIM; ++q)
            M[GRP_DIM * q + m] = col[q];
    }
#endif
}

/* T_ik = B_ik + sum_{lo <= j < hi} A_ij M_jk for rows [i0, i1) and columns [k0, k1) */
static void lie_block(const double* A, const double* M, const double* B, double* T, int i0,
                      int i1, int k0, int k1, int lo, int hi)
{
    for (int i = i0; i < i1; ++i)
        for (int k = k0; k < k1; ++k) {
            double acc = B ? B[GRP_DIM * i + k] : 0.0;
            for (int j = lo; j < hi; ++j)
                acc += A[GRP_DIM * i + j] * M[GRP_DIM * j + k];
            T[GRP_DIM * i + k] = acc;
        }
}

/* M <- A M + B (B may be NULL: A M) */
static void lie_horner(const double* A, double* M, const double* B)
{
    double T[GRP_DIM * GRP_DIM];
#ifdef GRP_AD_LOWER
    /* (A M)_ik sums j < L in the leading rows, j >= L in the trailing columns */
    enum { L = GRP_AD_LOWER };
    lie_block(A, M, B, T, 0, L, 0, L, 0, L);
    for (int i = 0; i < L; ++i)
        for (int k = L; k < GRP_DIM; ++k)
            T[GRP_DIM * i + k] = 0.0;
    lie_block(A, M, B, T, L, GRP_DIM, 0, L, 0, GRP_DIM);
    lie_block(A, M, B, T, L, GRP_DIM, L, GRP_DIM, L, GRP_DIM);
#else
    lie_block(A, M, B, T, 0, GRP_DIM, 0, GRP_DIM, 0, GRP_DIM);
#endif
    memcpy(M, T, sizeof T);
}

static void grp_dexpinv(const double* u, const double* w, int tangent, double* K,
                        grp_dexpinv_w* ws)
{
    (void)tangent;
    memcpy(ws->z[0], w, sizeof(double) * GRP_DIM);
    for (int k = 1; k <= LIE_TOP; ++k)
        grp_bracket(u, ws->z[k - 1], ws->z[k]);
    for (int q = 0; q < GRP_DIM; ++q) {
        double acc = 0.0;
        for (int k = LIE_TOP; k >= 1; --k)
            acc += LIE_BETA[k] * ws->z[k][q];
        K[q] = w[q] + acc;
    }
}

static void grp_dexpinv_jac(const double* u, const double* w, grp_dexpinv_w* ws)
{
    (void)w;
    double A[GRP_DIM * GRP_DIM], B[GRP_DIM * GRP_DIM];
    lie_ad(u, A);
    /* Ji = beta_0 I + A (beta_1 I + A (... + A beta_8 I)) */
    for (int q = 0; q < GRP_DIM * GRP_DIM; ++q)
        ws->Ji[q] = q % (GRP_DIM + 1) == 0 ? LIE_BETA[LIE_TOP] : 0.0;
    for (int k = LIE_TOP - 1; k >= 0; --k) {
        for (int q = 0; q < GRP_DIM * GRP_DIM; ++q)
            B[q] = q % (GRP_DIM + 1) == 0 ? LIE_BETA[k] : 0.0;
        lie_horner(A, ws->Ji, B);
    }
    /* D = -(ad_{y_0} + A (ad_{y_1} + ... + A ad_{y_7})) */
    for (int j = LIE_TOP - 1; j >= 0; --j) {
        double y[GRP_DIM];
        for (int q = 0; q < GRP_DIM; ++q) {
            double acc = 0.0;
            for (int k = j + 1; k <= LIE_TOP; ++k)
                acc += LIE_BETA[k] * ws->z[k - 1 - j][q];
            y[q] = -acc;
        }
        lie_ad(y, B);
        if (j == LIE_TOP - 1)
            memcpy(ws->D, B, sizeof B);
        else
            lie_horner(A, ws->D, B);
    }
}

static void grp_dexpinv_tangent(const grp_dexpinv_w* ws, const double* du, double* dw)
{
    double o[GRP_DIM];
    memcpy(o, dw, sizeof o);
    for (int q = 0; q < GRP_DIM; ++q) {
        double acc = 0.0;
        for (int k = 0; k < GRP_DIM; ++k)
            acc += ws->Ji[GRP_DIM * q + k] * o[k] + ws->D[GRP_DIM * q + k] * du[k];
        dw[q] = acc;
    }
}
