/* A toy system for compiling the C kernels of templates/c/kernels/ on their own
 * (tests/test_kernels.py, -Wall -Wextra -Werror -pedantic): what a generated
 * c_<name>.c defines around them, written by hand for one rotation R and one
 * vector w with Rdot = R hat(w), wdot = -P[0] w.
 *
 * -DTOY_KERNELS=1 includes so3.h, group_so3.h and cf4.h; 2 also rkmk.h; 3 also shoot.h
 * (each header after the ones it builds on).  kernel_constants.h is the block of statuses and
 * CF4 coefficients every generated source holds ahead of the kernels
 * (sasaki.derive.codegen.kernel_constants.render, written by the tests).  Every static kernel entry point is called from
 * an exported toy_* function, so that none is unused. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef TOY_KERNELS
#define TOY_KERNELS 3
#endif

#define N 12
#define NT 6
#define NG 6
#define NROT 1
#define NV 3
#define RK_S 2
#define RK_ROT_FREE 1

static const int ROT_OFF[NROT] = {0};
static const int ROT_TOFF[NROT] = {0};
static const int VEC_IDX[NV] = {9, 10, 11};
static const int VEC_TIDX[NV] = {3, 4, 5};

/* g = [omega, wdot] = [w, -P[0] w] */
static void eval_stage(const double* restrict y, const double* restrict P, double* restrict out)
{
    for (int q = 0; q < 3; ++q) {
        out[q] = y[9 + q];
        out[3 + q] = -P[0] * y[9 + q];
    }
}

/* d g / d (theta, w), NG x NT row-major: the stage map reads no rotation */
static void eval_stage_jac(const double* restrict y, const double* restrict P, double* restrict out)
{
    (void)y;
    memset(out, 0, sizeof(double) * NG * NT);
    for (int q = 0; q < 3; ++q) {
        out[q * NT + 3 + q] = 1.0;
        out[(3 + q) * NT + 3 + q] = -P[0];
    }
}

#include "kernel_constants.h"
#include "so3.h"
#include "group_so3.h"
#include "cf4.h"

/* the group seam of group_so3.h, every function called (the generated entry point
 * <name>_group_p of templates/c/system.c.jinja is the same switch) */
void toy_group(const double* a, const double* b, double* out)
{
    grp_exp(b, out);
    grp_log(a, out + 9);
    grp_jr_inv(b, out + 12);
    grp_jl_inv(b, out + 21);
    grp_between(a, out, out + 30);
    grp_rmul_exp(a, b, out + 39);
    grp_adjoint(a, out + 48);
    memcpy(out + 57, a, sizeof(double) * GRP_NMAT);
    grp_reorthonormalise(out + 57);
}

/* RKMK's slope of group_so3.h, K = J_r(u)^{-1} w, and its tangent dw <- Ji dw + D du
 * (kernels/rkmk.h calls them; here for TOY_KERNELS = 1, where rkmk.h is not included) */
void toy_dexpinv(const double* u, const double* w, const double* du, double* K, double* dw)
{
    grp_dexpinv_w ws;
    grp_dexpinv(u, w, 1, K, &ws);
    grp_dexpinv_jac(u, w, &ws);
    grp_dexpinv_tangent(&ws, du, dw);
}

int toy_cf4(const double* y0, double h, long n_steps, const double* P, double* states,
            double* stm, double* stm_all)
{
    return cf4_run(y0, 0.0, h, n_steps, P, states, stm, stm_all);
}

int toy_cf4_cols(const double* y0, double h, long n_steps, const double* P, int nc,
                 const int* cols, double* states, double* stm)
{
    return cf4_run_cols(y0, h, n_steps, P, nc, cols, states, stm, 0, 0);
}

#if TOY_KERNELS >= 2
#include "rkmk.h"

static void rk_sj_matvec(const double* restrict SJ, const double* restrict t, double* restrict dg)
{
    for (int q = 0; q < 3; ++q) {
        dg[q] = SJ[q * NT + 3 + q] * t[3 + q];
        dg[3 + q] = SJ[(3 + q) * NT + 3 + q] * t[3 + q];
    }
}

/* Heun's tableau: a = [[0, 0], [1, 0]], b = [1/2, 1/2] */
static void rk_increment(const rk_work* wk, int i, double h, double* restrict inc)
{
    for (int q = 0; q < NG; ++q)
        inc[q] = i == 0 ? 0.0 : i == 1 ? h * wk->K[0][q] : h * 0.5 * (wk->K[0][q] + wk->K[1][q]);
}

static void rk_dincrement(const rk_work* wk, int i, double h, int m, double* restrict dinc)
{
    for (int q = 0; q < m; ++q)
        dinc[q] = i == 0 ? 0.0
                : i == 1 ? h * wk->dK[0][q] : h * 0.5 * (wk->dK[0][q] + wk->dK[1][q]);
}

int toy_rk(const double* y0, double h, long n_steps, const double* P, int nc, const int* cols,
           double* states, double* stm)
{
    return rk_run_cols(y0, h, n_steps, P, nc, cols, states, stm, 0);
}
#endif

#if TOY_KERNELS >= 3
#include "shoot.h"

int toy_shoot_residual(const double* P, const int* ip, const double* dp, long steps,
                       const double* z, double* F, double* Jm, double* states)
{
    return shoot_residual(P, ip, dp, steps, z, F, Jm, states);
}

int toy_shoot_newton(const double* P, const int* ip, const double* dp, long steps, int mode,
                     double tol, double step_tol, int max_iter, int final_step, double* z,
                     double* Jm, double* F, double* states, double* hist, int hist_cap,
                     int* info, double* z_best, double* fn_best)
{
    return shoot_newton(P, ip, dp, steps, mode, tol, step_tol, max_iter, final_step, z, Jm, F,
                        states, hist, hist_cap, info, z_best, fn_best);
}

int toy_shoot_solve(const double* P, const int* ip, const double* dp, long n_c, long n_fixed,
                    long n_cap, int order, double coarse_tol, double tol, double step_tol,
                    double int_tol, int max_iter, double* z, double* F, double* states,
                    double* hist, int hist_cap, int* info, double* err, double* z_best,
                    double* fn_best)
{
    return shoot_solve(P, ip, dp, n_c, n_fixed, n_cap, order, coarse_tol, tol, step_tol,
                       int_tol, max_iter, z, F, states, hist, hist_cap, info, err, z_best,
                       fn_best);
}
#endif
