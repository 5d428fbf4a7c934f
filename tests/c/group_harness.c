/* The group headers of templates/c/kernels/ compiled on their own
 * (tests/test_group_kernels.py, -Wall -Wextra -Werror -pedantic): what a generated
 * c_<name>.c pastes ahead of the integrators, for one group chosen by -DGROUP_SO3,
 * -DGROUP_SE3 or -DGROUP_SE2, and every grp_* function called from one exported
 * switch, so that none is unused. */
#include <math.h>
#include <string.h>

#if defined(GROUP_SO3)
#include "so3.h"
#include "group_so3.h"
#elif defined(GROUP_SE3)
#include "so3.h"
#include "group_se3.h"
#include "lie_series.h"
#elif defined(GROUP_SE2)
#include "group_se2.h"
#include "lie_series.h"
#else
#error "define GROUP_SO3, GROUP_SE3 or GROUP_SE2"
#endif

/* one operation per call: a, b inputs (GRP_NMAT or GRP_DIM entries as the operation
 * reads them), out its result; returns 0, or 1 for an unknown op.
 *  0 sizes [GRP_DIM, GRP_NMAT]   1 exp(a)        2 log(a)        3 J_r^{-1}(a)
 *  4 J_l^{-1}(a)                 5 a^{-1} b      6 a exp(b)      7 Ad_a
 *  8 a reorthonormalised         9 a b (grp_mul)
 * 10 [E, Ad, Jr] of grp_factor_exp(a): exp(a), Ad_{exp(a)}^{-1}, J_r(a)
 * 11 grp_factor_tangent of grp_factor_exp(a) on th = b[0..D), da = b[D..2D), nc = 1
 * 12 [K, Ji, D] of grp_dexpinv(a, b) and grp_dexpinv_jac
 * 13 grp_dexpinv_tangent of (a, b[0..D)) on dw = b[D..2D), du = b[2D..3D)
 * 14 K of grp_dexpinv(a, b) without the tangent (the plain step) */
int grp_harness(int op, const double* a, const double* b, double* out)
{
    const int d = GRP_DIM, dd = GRP_DIM * GRP_DIM;
    grp_factor f;
    grp_dexpinv_w ws;
    switch (op) {
    case 0:
        out[0] = GRP_DIM;
        out[1] = GRP_NMAT;
        return 0;
    case 1:
        grp_exp(a, out);
        return 0;
    case 2:
        grp_log(a, out);
        return 0;
    case 3:
        grp_jr_inv(a, out);
        return 0;
    case 4:
        grp_jl_inv(a, out);
        return 0;
    case 5:
        grp_between(a, b, out);
        return 0;
    case 6:
        grp_rmul_exp(a, b, out);
        return 0;
    case 7:
        grp_adjoint(a, out);
        return 0;
    case 8:
        memcpy(out, a, sizeof(double) * GRP_NMAT);
        grp_reorthonormalise(out);
        return 0;
    case 9:
        grp_mul(a, b, out);
        return 0;
    case 10: {
        grp_factor_exp(a, 1, &f);
        memcpy(out, f.E, sizeof(double) * GRP_NMAT);
#if defined(GROUP_SO3)
        for (int i = 0; i < 3; ++i) /* Ad_{E}^{-1} = E^T on so(3) */
            for (int k = 0; k < 3; ++k)
                out[GRP_NMAT + 3 * i + k] = f.E[3 * k + i];
#else
        memcpy(out + GRP_NMAT, f.Ad, sizeof(double) * dd);
#endif
        memcpy(out + GRP_NMAT + dd, f.Jr, sizeof(double) * dd);
        return 0;
    }
    case 11:
        grp_factor_exp(a, 1, &f);
        grp_factor_tangent(&f, b, b + d, 1, out);
        return 0;
    case 12:
        grp_dexpinv(a, b, 1, out, &ws);
        grp_dexpinv_jac(a, b, &ws);
        memcpy(out + d, ws.Ji, sizeof(double) * dd);
        memcpy(out + d + dd, ws.D, sizeof(double) * dd);
        return 0;
    case 13: {
        double K[GRP_DIM];
        grp_dexpinv(a, b, 1, K, &ws);
        grp_dexpinv_jac(a, b, &ws);
        memcpy(out, b + d, sizeof(double) * d);
        grp_dexpinv_tangent(&ws, b + 2 * d, out);
        return 0;
    }
    case 14: /* the plain step's K (no tangent) */
        grp_dexpinv(a, b, 0, out, &ws);
        return 0;
    default:
        return 1;
    }
}
