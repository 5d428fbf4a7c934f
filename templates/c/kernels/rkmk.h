/* RKMK kernel (templates/c/kernels/rkmk.h): static C99, inlined verbatim into every
 * generated c_<name>.c after kernels/cf4.h (it reuses cf4_reorthogonalise, bad_cols,
 * and the step primitives of the group header, kernels/group_<g>.h: grp_factor_exp,
 * grp_mul, grp_factor_tangent, grp_dexpinv, grp_dexpinv_jac, grp_dexpinv_tangent).
 * Besides what cf4.h needs, the including file defines
 *   RK_S         the number of stages of the tableau,
 *   RK_ROT_FREE  1 if the stage map reads no group entry (a left-invariant system): the
 *                stages then need only the algebra increments u_i, not
 *                g_i = g exp(hat(u_i)) or their tangents; else 0,
 * before this header, and rk_sj_matvec, rk_increment, rk_dincrement (declared
 * below) after it. */

/* ------------------------------------------------------------------------
 * RKMK: Runge-Kutta-Munthe-Kaas on an explicit tableau of RK_S stages (the
 * generated code supplies DOP853 of sasaki/tableaux.py, order 8: RKMK8).  For
 * one step from (R, v) every group field is written R exp(hat(u(t))) with
 * u(0) = 0, so that (Rdot = R hat(omega))
 *   u' = dexp_{-u}^{-1}(omega) = J_r(u)^{-1} omega
 * (grp_dexpinv of the group header: on SO(3) exactly, the closed form below, no
 * truncated commutator series; on SE(3) and SE(2) the Bernoulli series through
 * ad_u^8, kernels/lie_series.h, which keeps the order 8 of the tableau), and
 * (u, v) is a Euclidean ODE to which the tableau applies unchanged:
 *   u_i = h sum_j a_ij K_j,   R_i = R exp(hat(u_i)),   v_i = v + h sum_j a_ij k_j,
 *   K_i = J_r(u_i)^{-1} omega(R_i, v_i),   k_i = f_v(R_i, v_i),
 *   R' = R exp(h sum_j b_j K_j),   v' = v + h sum_j b_j k_j.
 * The order is the tableau's (Munthe-Kaas 1998), and R stays on SO(3) to
 * round-off (each step ends with the Newton-Schulz step of the CF4 kernel).
 * The formulas below are SO(3)'s, R a rotation and theta, u, omega 3-vectors; on
 * another group the same with its Ad, J_r and dexp^{-1} (the group header).
 * At 1e-10 on the paper's nominal trajectories it needs about 30x fewer
 * steps than CF4 (12x fewer stage evaluations).
 *
 * J_r(u)^{-1} = I + hat(u)/2 + d(s) hat(u)^2, s = |u|^2, with
 *   d(s) = 1/s - cot(t/2)/(2t) = sum_{n>=1} |B_2n|/(2n)! s^(n-1)   (t = |u|).
 *
 * Sensitivities: the exact derivative of this discrete step map, forward
 * mode, in the trivialised coordinates of the CF4 kernel (dR = R hat(theta)),
 * for the columns cols[0..nc-1] (nc = 0: plain step).  For a stage
 *   du_i = h sum_j a_ij dK_j,   theta_i = exp(hat(u_i))^T theta + J_r(u_i) du_i,
 *   dK_i = J_r(u_i)^{-1} d(omega_i) + D(u_i, omega_i) du_i,
 *   D(u, w) = d/du [J_r(u)^{-1} w]
 *           = -hat(w)/2 + d ((u.w) I + u w^T - 2 w u^T) + 2 d'(s) (u x (u x w)) u^T,
 * and d(omega_i), dk_i from the generated stage Jacobian.
 * ------------------------------------------------------------------------ */

/* Tangents are stored direction-major: direction c of a tangent X is the
 * contiguous row X[c * NT .. c * NT + NT) (X[c * NG ..] for stage maps). */
typedef struct {
    double y[N];                    /* stage state */
    double g[NG];                   /* stage map: the group fields' velocities, then vector rhs */
    double u[GRP_DIM * NROT];       /* algebra increments u_i of the group fields */
    double T[NT * NT];              /* tangent of the stage state, nc x NT */
    double du[NT * GRP_DIM * NROT]; /* tangent of u_i, nc x GRP_DIM NROT */
} rk_stage;

/* the stage slopes, contiguous (the combinations read them all, stage after stage):
 * K[i] = J_r(u_i)^{-1} omega_i per group field, then k_i; dK[i] its tangent, nc x NG */
typedef struct {
    double K[RK_S][NG];
    double dK[RK_S][NT * NG];
    rk_stage st[RK_S];
} rk_work;

/* Generated per system and tableau (templates/c/rkmk_tables.c.jinja), defined after
 * this header: the unrolled structural nonzeros of the stage Jacobian (row-major
 * NG x NT; every other entry is exactly 0), dg = SJ t for one direction; and the
 * tableau's nonzeros, so that every stage is one fixed loop over contiguous slopes:
 * inc = h sum_j a_ij K_j for stage i (i = RK_S: the weights b), and the same for the
 * tangents dK (m = NG nc entries). */
static void rk_sj_matvec(const double* restrict SJ, const double* restrict t, double* restrict dg);
static void rk_increment(const rk_work* wk, int i, double h, double* restrict inc);
static void rk_dincrement(const rk_work* wk, int i, double h, int m, double* restrict dinc);

/* ydst (and Tdst, u_out, du_out) from y, Phi and h sum_{j < i} a_ij K_j (stage i; i = RK_S:
 * the step's weights b); with
 * full = 0 the group entries of ydst and their tangents are not formed */
static void rk_combine(const double* y, const double* Phi, const rk_work* wk, int stage, double h,
                       int nc, int full, double* ydst, double* Tdst, double* u_out,
                       double* du_out)
{
    double inc[NG];
    grp_factor f[NROT];
    rk_increment(wk, stage, h, inc);
    for (int r = 0; r < NROT; ++r) {
        const double* a = inc + GRP_DIM * r;
        for (int q = 0; q < GRP_DIM; ++q)
            u_out[GRP_DIM * r + q] = a[q];
        if (!full)
            continue;
        grp_factor_exp(a, nc != 0, &f[r]);
        grp_mul(y + ROT_OFF[r], f[r].E, ydst + ROT_OFF[r]);
    }
    for (int q = 0; q < NV; ++q)
        ydst[VEC_IDX[q]] = y[VEC_IDX[q]] + inc[GRP_DIM * NROT + q];
    if (nc == 0)
        return;
    double dinc[NT * NG];
    rk_dincrement(wk, stage, h, NG * nc, dinc);
    for (int c = 0; c < nc; ++c) {
        const double* dc = dinc + c * NG;
        const double* base = Phi + c * NT;
        double* out = Tdst + c * NT;
        for (int r = 0; r < NROT; ++r) {
            const double* du = dc + GRP_DIM * r;
            for (int q = 0; q < GRP_DIM; ++q)
                du_out[c * GRP_DIM * NROT + GRP_DIM * r + q] = du[q];
            if (full)
                grp_factor_tangent(&f[r], base + ROT_TOFF[r], du, 1, out + ROT_TOFF[r]);
        }
        for (int q = 0; q < NV; ++q)
            out[VEC_TIDX[q]] = base[VEC_TIDX[q]] + dc[GRP_DIM * NROT + q];
    }
}

/* the stage map at s->y, K = K_i, and (nc > 0) their tangents dK */
static void rk_eval(rk_stage* s, double* K, double* dK, const double* P, int nc, double* SJ)
{
    grp_dexpinv_w ws[NROT];
    eval_stage(s->y, P, s->g);
    for (int r = 0; r < NROT; ++r)
        grp_dexpinv(s->u + GRP_DIM * r, s->g + GRP_DIM * r, nc, K + GRP_DIM * r, &ws[r]);
    for (int q = GRP_DIM * NROT; q < NG; ++q)
        K[q] = s->g[q];
    if (nc == 0)
        return;
    eval_stage_jac(s->y, P, SJ);
    for (int c = 0; c < nc; ++c)
        rk_sj_matvec(SJ, s->T + c * NT, dK + c * NG);
    for (int r = 0; r < NROT; ++r) {
        grp_dexpinv_jac(s->u + GRP_DIM * r, s->g + GRP_DIM * r, &ws[r]);
        for (int c = 0; c < nc; ++c) /* dK holds d(omega_i) */
            grp_dexpinv_tangent(&ws[r], s->du + c * GRP_DIM * NROT + GRP_DIM * r,
                                dK + c * NG + GRP_DIM * r);
    }
}

/* one RKMK step y -> ynew (and the NT x nc tangent Phi -> Phinew) */
static void rk_step(const double* y, const double* Phi, double h, const double* P, int nc,
                    double* ynew, double* Phinew, rk_work* wk, double* SJ)
{
    double u[GRP_DIM * NROT], du[NT * GRP_DIM * NROT];
    for (int i = 0; i < RK_S; ++i) {
        rk_stage* s = wk->st + i;
        rk_combine(y, Phi, wk, i, h, nc, !RK_ROT_FREE, s->y, s->T, s->u, s->du);
        rk_eval(s, wk->K[i], wk->dK[i], P, nc, SJ);
    }
    rk_combine(y, Phi, wk, RK_S, h, nc, 1, ynew, Phinew, u, du);
    cf4_reorthogonalise(ynew);
}

/* states[(n_steps+1)*N] (row 0 = y0); with nc > 0 the final tangent of the
 * directions cols[0..nc-1] in stm (NT x nc, row-major; optional).  Returns STATUS_OK,
 * STATUS_BAD_ARGUMENTS if n_steps < 0, nc is not in 0..NT or a column index is out of
 * range, or STATUS_LIMIT_SPENT once the run limit lim (optional, cf4.h's lim_spent) is
 * spent. */
static int rk_run_cols(const double* y0, double h, long n_steps, const double* P, int nc,
                       const int* cols, double* states, double* stm, double* lim)
{
    if (bad_cols(n_steps, nc, cols))
        return STATUS_BAD_ARGUMENTS;
    const size_t tb = sizeof(double) * NT * (size_t)nc;
    rk_work wk;
    double SJ[NG * NT], Phi[NT * NT], Phinew[NT * NT];
    memcpy(states, y0, sizeof(double) * N);
    memset(Phi, 0, tb);
    for (int c = 0; c < nc; ++c)
        Phi[c * NT + cols[c]] = 1.0;
    for (long k = 0; k < n_steps; ++k) {
        if (lim_spent(lim))
            return STATUS_LIMIT_SPENT;
        rk_step(states + k * N, Phi, h, P, nc, states + (k + 1) * N, Phinew, &wk, SJ);
        if (nc)
            memcpy(Phi, Phinew, tb);
    }
    if (stm) /* to the row-major NT x nc of the interface */
        for (int k = 0; k < NT; ++k)
            for (int c = 0; c < nc; ++c)
                stm[k * nc + c] = Phi[c * NT + k];
    return STATUS_OK;
}
