/* RKMK kernel (templates/c/kernels/rkmk.h): static C99, inlined verbatim into every
 * generated c_<name>.c after kernels/cf4.h (it reuses cf4_reorthogonalise, bad_cols,
 * and the SO(3) primitives of kernels/group_so3.h: so3_coeffs, so3_exp, so3_jr,
 * so3_mul, so3_jrinv_d and the table SO3_JRINV_D).  Besides what cf4.h needs, the
 * including file defines
 *   RK_S         the number of stages of the tableau,
 *   RK_ROT_FREE  1 if the stage map reads no rotation (a left-invariant system): the
 *                stages then need only the algebra increments u_i, not
 *                R_i = R exp(hat(u_i)) or their tangents; else 0,
 * before this header, and rk_sj_matvec, rk_increment, rk_dincrement (declared
 * below) after it. */

/* ------------------------------------------------------------------------
 * RKMK: Runge-Kutta-Munthe-Kaas on an explicit tableau of RK_S stages (the
 * generated code supplies DOP853 of sasaki/tableaux.py, order 8: RKMK8).  For
 * one step from (R, v) every rotation is written R exp(hat(u(t))) with
 * u(0) = 0, so that (Rdot = R hat(omega))
 *   u' = dexp_{-u}^{-1}(omega) = J_r(u)^{-1} omega,
 * exactly (the closed form of SO(3), no truncated commutator series), and
 * (u, v) is a Euclidean ODE to which the tableau applies unchanged:
 *   u_i = h sum_j a_ij K_j,   R_i = R exp(hat(u_i)),   v_i = v + h sum_j a_ij k_j,
 *   K_i = J_r(u_i)^{-1} omega(R_i, v_i),   k_i = f_v(R_i, v_i),
 *   R' = R exp(h sum_j b_j K_j),   v' = v + h sum_j b_j k_j.
 * The order is the tableau's (Munthe-Kaas 1998), and R stays on SO(3) to
 * round-off (each step ends with the Newton-Schulz step of the CF4 kernel).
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

/* d(s) of J_r(u)^{-1} alone (the plain step; the table SO3_JRINV_D of
 * kernels/group_so3.h): for s < 1e-2, the stage increments of any reasonable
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

/* Tangents are stored direction-major: direction c of a tangent X is the
 * contiguous row X[c * NT .. c * NT + NT) (X[c * NG ..] for stage maps). */
typedef struct {
    double y[N];             /* stage state */
    double g[NG];            /* stage map: omegas, then vector rhs */
    double u[3 * NROT];      /* algebra increments u_i of the rotations */
    double T[NT * NT];       /* tangent of the stage state, nc x NT */
    double du[NT * 3 * NROT]; /* tangent of u_i, nc x 3 NROT */
} rk_stage;

/* the stage slopes, contiguous (the combinations read them all, stage after stage):
 * K[i] = J_r(u_i)^{-1} omega_i per rotation, then k_i; dK[i] its tangent, nc x NG */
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
 * full = 0 the rotation entries of ydst and their tangents are not formed */
static void rk_combine(const double* y, const double* Phi, const rk_work* wk, int stage, double h,
                       int nc, int full, double* ydst, double* Tdst, double* u_out,
                       double* du_out)
{
    double inc[NG], E[NROT][9], Jr[NROT][9];
    rk_increment(wk, stage, h, inc);
    for (int r = 0; r < NROT; ++r) {
        const double* a = inc + 3 * r;
        for (int q = 0; q < 3; ++q)
            u_out[3 * r + q] = a[q];
        if (!full)
            continue;
        double s1, s2, s3;
        so3_coeffs(a, &s1, &s2, nc ? &s3 : 0);
        so3_exp(a, s1, s2, E[r]);
        if (nc)
            so3_jr(a, s2, s3, Jr[r]);
        so3_mul(y + ROT_OFF[r], E[r], ydst + ROT_OFF[r]);
    }
    for (int q = 0; q < NV; ++q)
        ydst[VEC_IDX[q]] = y[VEC_IDX[q]] + inc[3 * NROT + q];
    if (nc == 0)
        return;
    double dinc[NT * NG];
    rk_dincrement(wk, stage, h, NG * nc, dinc);
    for (int c = 0; c < nc; ++c) {
        const double* dc = dinc + c * NG;
        const double* base = Phi + c * NT;
        double* out = Tdst + c * NT;
        for (int r = 0; r < NROT; ++r) {
            const double* du = dc + 3 * r;
            for (int q = 0; q < 3; ++q)
                du_out[c * 3 * NROT + 3 * r + q] = du[q];
            if (!full)
                continue;
            const double* th = base + ROT_TOFF[r];
            for (int q = 0; q < 3; ++q)
                out[ROT_TOFF[r] + q] = E[r][q] * th[0] + E[r][3 + q] * th[1] + E[r][6 + q] * th[2]
                                     + Jr[r][3 * q] * du[0] + Jr[r][3 * q + 1] * du[1]
                                     + Jr[r][3 * q + 2] * du[2];
        }
        for (int q = 0; q < NV; ++q)
            out[VEC_TIDX[q]] = base[VEC_TIDX[q]] + dc[3 * NROT + q];
    }
}

/* the stage map at s->y, K = K_i, and (nc > 0) their tangents dK */
static void rk_eval(rk_stage* s, double* K, double* dK, const double* P, int nc, double* SJ)
{
    eval_stage(s->y, P, s->g);
    double dcoef[NROT], ddcoef[NROT];
    for (int r = 0; r < NROT; ++r) {
        const double* u = s->u + 3 * r;
        const double* w = s->g + 3 * r;
        const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        double d, dd = 0.0;
        if (nc)
            so3_jrinv_d(uu, &d, &dd);
        else
            d = so3_jrinv_d0(uu);
        const double w1[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                              u[0] * w[1] - u[1] * w[0]};
        const double w2[3] = {u[1] * w1[2] - u[2] * w1[1], u[2] * w1[0] - u[0] * w1[2],
                              u[0] * w1[1] - u[1] * w1[0]};
        for (int q = 0; q < 3; ++q)
            K[3 * r + q] = w[q] + 0.5 * w1[q] + d * w2[q];
        dcoef[r] = d;
        ddcoef[r] = dd;
    }
    for (int q = 3 * NROT; q < NG; ++q)
        K[q] = s->g[q];
    if (nc == 0)
        return;
    eval_stage_jac(s->y, P, SJ);
    for (int c = 0; c < nc; ++c)
        rk_sj_matvec(SJ, s->T + c * NT, dK + c * NG);
    for (int r = 0; r < NROT; ++r) {
        const double* u = s->u + 3 * r;
        const double* w = s->g + 3 * r;
        const double d = dcoef[r], dd = ddcoef[r];
        const double uw = u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
        const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        double w2[3], Ji[9], D[9];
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
        /* D (header) */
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
        for (int c = 0; c < nc; ++c) {
            double* dw = dK + c * NG + 3 * r; /* holds d(omega_i) */
            const double* du = s->du + c * 3 * NROT + 3 * r;
            const double o0 = dw[0], o1 = dw[1], o2 = dw[2];
            for (int q = 0; q < 3; ++q)
                dw[q] = Ji[3 * q] * o0 + Ji[3 * q + 1] * o1 + Ji[3 * q + 2] * o2
                      + D[3 * q] * du[0] + D[3 * q + 1] * du[1] + D[3 * q + 2] * du[2];
        }
    }
}

/* one RKMK step y -> ynew (and the NT x nc tangent Phi -> Phinew) */
static void rk_step(const double* y, const double* Phi, double h, const double* P, int nc,
                    double* ynew, double* Phinew, rk_work* wk, double* SJ)
{
    double u[3 * NROT], du[NT * 3 * NROT];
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
