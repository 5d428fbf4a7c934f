/* The integrator kernels (templates/c/kernels/cf4.h, rkmk.h) on a group other than
 * SO(3), compiled on their own (tests/test_lie_integrate.py): a hand-written geodesic
 * system of a left-invariant metric I on SE(3) (-DGROUP_SE3) or SE(2) (-DGROUP_SE2),
 * the Euler-Poincare flow
 *   g' = g hat(W),   I W' = ad_W^T I W,
 * state [g (GRP_NMAT entries), W (GRP_DIM)], parameters P = [I, Iinv] (row-major).
 * What a generated c_<name>.c defines around the kernels, written by hand (the stage
 * map from grp_bracket of the group header), and the RKMK tableau's tables as loops
 * over RK_A and RK_B, which the tests fill in (the text TABLEAU below). */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "kernel_constants.h"
#if defined(GROUP_SE3)
#include "so3.h"
#include "group_se3.h"
#elif defined(GROUP_SE2)
#include "group_se2.h"
#else
#error "define GROUP_SE3 or GROUP_SE2"
#endif
#include "lie_series.h"

#define D GRP_DIM
#define N (GRP_NMAT + GRP_DIM)
#define NT (2 * GRP_DIM)
#define NG (2 * GRP_DIM)
#define NROT 1
#define NV GRP_DIM
#define RK_ROT_FREE 1

static const int ROT_OFF[NROT] = {0};
static const int ROT_TOFF[NROT] = {0};
#if defined(GROUP_SE3)
static const int VEC_IDX[NV] = {16, 17, 18, 19, 20, 21};
static const int VEC_TIDX[NV] = {6, 7, 8, 9, 10, 11};
#else
static const int VEC_IDX[NV] = {9, 10, 11};
static const int VEC_TIDX[NV] = {3, 4, 5};
#endif

/* TABLEAU: #define RK_S and static const double RK_A[RK_S][RK_S], RK_B[RK_S] */

/* y = M x, D x D */
static void lh_mv(const double* M, const double* x, double* y)
{
    for (int i = 0; i < D; ++i) {
        double acc = 0.0;
        for (int k = 0; k < D; ++k)
            acc += M[D * i + k] * x[k];
        y[i] = acc;
    }
}

/* out = [W, Iinv ad_W^T I W] */
static void eval_stage(const double* restrict y, const double* restrict P, double* restrict out)
{
    const double* W = y + GRP_NMAT;
    double m[D], A[D * D], f[D];
    lh_mv(P, W, m);
    lie_ad(W, A);
    for (int i = 0; i < D; ++i) {
        double acc = 0.0;
        for (int j = 0; j < D; ++j)
            acc += A[D * j + i] * m[j];
        f[i] = acc;
    }
    memcpy(out, W, sizeof(double) * D);
    lh_mv(P + D * D, f, out + D);
}

/* d stage / d (theta, W): [[0, 1], [0, Iinv M]], M d = ad_d^T I W + ad_W^T I d,
 * (ad_d^T m)_i = m . [d, e_i] = -(ad_{e_i}^T m) . d */
static void eval_stage_jac(const double* restrict y, const double* restrict P,
                           double* restrict out)
{
    const double* W = y + GRP_NMAT;
    double m[D], A[D * D], E[D * D], M[D * D];
    lh_mv(P, W, m);
    lie_ad(W, A);
    for (int i = 0; i < D; ++i) {
        double e[D];
        for (int q = 0; q < D; ++q)
            e[q] = q == i ? 1.0 : 0.0;
        lie_ad(e, E);
        for (int k = 0; k < D; ++k) {
            double acc = 0.0;
            for (int j = 0; j < D; ++j)
                acc += -E[D * j + k] * m[j] + A[D * j + i] * P[D * j + k];
            M[D * i + k] = acc;
        }
    }
    memset(out, 0, sizeof(double) * NG * NT);
    for (int q = 0; q < D; ++q)
        out[q * NT + D + q] = 1.0;
    for (int i = 0; i < D; ++i)
        for (int k = 0; k < D; ++k) {
            double acc = 0.0;
            for (int j = 0; j < D; ++j)
                acc += P[D * D + D * i + j] * M[D * j + k];
            out[(D + i) * NT + D + k] = acc;
        }
}

#include "cf4.h"
#include "rkmk.h"

/* dg = SJ t over the nonzeros of SJ only, as the generated tables: with RK_ROT_FREE the
 * stages leave the group rows of their tangents unformed (their columns of SJ are 0) */
static void rk_sj_matvec(const double* restrict SJ, const double* restrict t, double* restrict dg)
{
    for (int i = 0; i < NG; ++i) {
        double acc = 0.0;
        for (int k = 0; k < NT; ++k)
            if (SJ[i * NT + k] != 0.0)
                acc += SJ[i * NT + k] * t[k];
        dg[i] = acc;
    }
}

static void rk_increment(const rk_work* wk, int i, double h, double* restrict inc)
{
    const double* a = i < RK_S ? RK_A[i] : RK_B;
    for (int q = 0; q < NG; ++q) {
        double acc = 0.0;
        for (int j = 0; j < i && j < RK_S; ++j)
            acc += a[j] * wk->K[j][q];
        inc[q] = h * acc;
    }
}

static void rk_dincrement(const rk_work* wk, int i, double h, int m, double* restrict dinc)
{
    const double* a = i < RK_S ? RK_A[i] : RK_B;
    for (int q = 0; q < m; ++q) {
        double acc = 0.0;
        for (int j = 0; j < i && j < RK_S; ++j)
            acc += a[j] * wk->dK[j][q];
        dinc[q] = h * acc;
    }
}

void lie_stage(const double* y, const double* P, double* out) { eval_stage(y, P, out); }

void lie_stage_jac(const double* y, const double* P, double* out) { eval_stage_jac(y, P, out); }

int lie_cf4(const double* y0, double h, long n_steps, const double* P, double* states,
            double* stm)
{
    return cf4_run(y0, 0.0, h, n_steps, P, states, stm, 0);
}

int lie_rk(const double* y0, double h, long n_steps, const double* P, int nc, const int* cols,
           double* states, double* stm)
{
    return rk_run_cols(y0, h, n_steps, P, nc, cols, states, stm, 0);
}
