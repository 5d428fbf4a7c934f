/* CF4 kernel (templates/c/kernels/cf4.h): static C99, inlined verbatim into every
 * generated c_<name>.c by templates/c/system.c.jinja, which exports its entry points.
 * The including file provides <math.h>, <string.h>, <time.h> (with
 * _POSIX_C_SOURCE >= 199309L, for clock_gettime) and the system:
 *   N, NT, NG, NROT, NV (state, trivialised, stage-map sizes; group fields, vectors),
 *   ROT_OFF[NROT], ROT_TOFF[NROT], VEC_IDX[NV], VEC_TIDX[NV] (offsets in y and in
 *   the trivialised tangent), and the generated stage map
 *   eval_stage(y[N], P, g[NG]) and its Jacobian eval_stage_jac(y[N], P, SJ[NG*NT]);
 * and the block of templates/c/kernel_constants.c.jinja: the return statuses
 * STATUS_<NAME> (sasaki.status.Status) and CF4's coefficients CF4_S2 .. CF4_OV
 * (sasaki.tableaux.CF4), rendered from their one home by make derive; and, before
 * this header, the group header kernels/group_<g>.h (GRP_DIM, GRP_NMAT and the step
 * primitives grp_factor_exp, grp_mul, grp_factor_tangent, grp_reorthonormalise it
 * steps each of the NROT group fields with: GRP_NMAT entries at ROT_OFF[r] of y,
 * GRP_DIM trivialised coordinates at ROT_TOFF[r], GRP_DIM stage-map entries at
 * GRP_DIM r).  The formulas below are SO(3)'s; on another group the same with its
 * exp, Ad and J_r. */

/* ------------------------------------------------------------------------
 * CF4: the fourth-order commutator-free Lie-group method of Celledoni,
 * Marthinsen and Owren (2003), which generalises Crouch-Grossman.  It is stated
 * for left actions y' = A(y) y; with R^T' = -hat(omega) R^T it becomes, for
 * Rdot = R hat(omega) (omega_j = body velocity at stage j, products act on the
 * right, leftmost factor first):
 *   R2 = R exp(h/2 w1)                     v2 = v + h/2 k1
 *   R3 = R exp(h/2 w2)                     v3 = v + h/2 k2
 *   R4 = R2 exp(h (w3 - w1/2))             v4 = v + h k3
 *   R' = R exp(h (3w1+2w2+2w3-w4)/12) exp(h (-w1+2w2+2w3+3w4)/12)
 *   v' = v + h (k1 + 2k2 + 2k3 + k4)/6      (classical RK4 on vector parts)
 * with exact SO(3) exponentials, so R stays on SO(3) to round-off.  Products
 * of 2e5 exponentials would still let round-off random-walk away from SO(3)
 * (~1e-13 after 1e5 steps), so each step ends with one Newton-Schulz step
 * R <- R (3 I - R^T R) / 2: it moves R by O(|R^T R - I|) = O(1e-16), and its
 * derivative on tangent vectors R hat(theta) is the identity, so the
 * sensitivities below are unchanged.
 *
 * Sensitivities: the exact derivative of this discrete step map (forward
 * mode).  Rotation perturbations are left-trivialised, dR = R hat(theta); for
 * R' = R exp(hat(a)):  theta' = exp(hat(a))^T theta + Jr(a) da, with Jr the
 * right Jacobian of exp; vector tangents use the generated stage Jacobian.
 * The state-transition matrix maps (theta_0, dv_0) to (theta_n, dv_n) in the
 * trivialised coordinates (layout order, each R replaced by its 3 thetas),
 * NT x NT row-major.
 *
 * One code path serves the plain step, the full STM and selected columns:
 * the tangent is NT x nc (row-major, stride nc), started at the unit vectors
 * cols[0..nc-1]; nc = 0 is the plain step (no stage Jacobian at all) and
 * nc = NT with cols = 0..NT-1 the full STM.  Newton needs only some columns
 * (9 of 18 for the first segment of a quintic; the theta columns of a
 * left-invariant flow are known in closed form, see sasaki.bvp.kernel), so
 * <name>_cf4_sens_cols_p propagates just those.  Inner loops run over the
 * columns without branches: stage coefficients and structural zeros of the
 * stage Jacobian are tested once per row, not once per entry.
 * ------------------------------------------------------------------------ */

/* ------------------------------------------------------------------------
 * Run limits (sasaki.bvp.budget.RunLimit): a long run may be handed
 * lim[3] = {deadline, max_steps, steps}: a CLOCK_MONOTONIC deadline in
 * seconds, a budget of steps, and the steps taken so far under it (updated,
 * so that one budget spans several runs); lim = NULL is no limit.  A run
 * asks lim_spent before every step: before the first step of the budget and
 * every LIM_EVERY steps after it, it reads the clock (a few tens of ns
 * against a step's microseconds); then it counts the step.  Once either is
 * spent the run returns STATUS_LIMIT_SPENT, its states after the last step taken
 * left unwritten.  The check
 * only reads and counts: a run it does not stop is unchanged bit for bit.
 * ------------------------------------------------------------------------ */
#define LIM_EVERY 64

static int lim_spent(double* lim)
{
    if (!lim)
        return 0;
    const double k = lim[2];
    if (k >= lim[1])
        return 1;
    if (fmod(k, (double)LIM_EVERY) == 0.0) {
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        if ((double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec >= lim[0])
            return 1;
    }
    lim[2] = k + 1.0;
    return 0;
}

typedef struct {
    double y[N];        /* stage state */
    double g[NG];       /* stage map: omegas, then vector rhs */
    double T[NT * NT];  /* tangent of the stage state (trivialised), NT x nc */
    double dg[NG * NT]; /* tangent of the stage map, NG x nc */
} cf4_stage;

static void cf4_eval(cf4_stage* s, const double* P, int nc, double* SJ)
{
    eval_stage(s->y, P, s->g);
    if (nc == 0)
        return;
    eval_stage_jac(s->y, P, SJ);
    for (int i = 0; i < NG; ++i) {
        double* row = s->dg + i * nc;
        for (int c = 0; c < nc; ++c)
            row[c] = 0.0;
        for (int k = 0; k < NT; ++k) {
            const double a = SJ[i * NT + k];
            if (a == 0.0) /* most of the stage Jacobian is structurally zero */
                continue;
            const double* Tk = s->T + k * nc;
            for (int c = 0; c < nc; ++c)
                row[c] += a * Tk[c];
        }
    }
}

/* the stages j with c[j] != 0 (at least one), in stage order: their coefficients w and
 * stage maps g + off.  Sums over them are the same floating-point operations, in the
 * same order, as over all four stages; three of the five updates use one stage. */
static int cf4_terms(const cf4_stage* st, const double* c, int off, const double** g, double* w)
{
    int nj = 0;
    for (int j = 0; j < 4; ++j)
        if (c[j] != 0.0) {
            g[nj] = st[j].g + off;
            w[nj++] = c[j];
        }
    return nj;
}

/* group fields of ydst = those of ybase times exp(h sum_j c_j omega_j) */
static void cf4_rot_factor(const double* ybase, const double* Tbase, const cf4_stage* st,
                           const double* c, double h, int nc, double* ydst, double* Tdst)
{
    const double* g[4];
    double w[4];
    const int nj = cf4_terms(st, c, 0, g, w);
    for (int r = 0; r < NROT; ++r) {
        double a[GRP_DIM], Rn[GRP_NMAT];
        grp_factor f;
        for (int q = 0; q < GRP_DIM; ++q) {
            double acc = w[0] * g[0][GRP_DIM * r + q];
            for (int m = 1; m < nj; ++m)
                acc += w[m] * g[m][GRP_DIM * r + q];
            a[q] = acc * h;
        }
        grp_factor_exp(a, nc != 0, &f);
        grp_mul(ybase + ROT_OFF[r], f.E, Rn);
        memcpy(ydst + ROT_OFF[r], Rn, sizeof Rn);
        if (nc == 0)
            continue;
        /* dc = h sum_j c_j d(omega_j), GRP_DIM x nc */
        double dc[GRP_DIM * NT];
        for (int q = 0; q < GRP_DIM * nc; ++q)
            dc[q] = 0.0;
        for (int j = 0; j < 4; ++j) {
            if (c[j] == 0.0)
                continue;
            const double wj = h * c[j];
            const double* src = st[j].dg + GRP_DIM * r * nc;
            for (int q = 0; q < GRP_DIM * nc; ++q)
                dc[q] += wj * src[q];
        }
        /* theta' = Ad_{exp(a)}^{-1} theta + Jr dc */
        grp_factor_tangent(&f, Tbase + ROT_TOFF[r] * nc, dc, nc, Tdst + ROT_TOFF[r] * nc);
    }
}

/* vector entries of ydst = those of ybase + h sum_j c_j k_j */
static void cf4_vec_update(const double* ybase, const double* Tbase, const cf4_stage* st,
                           const double* c, double h, int nc, double* ydst, double* Tdst)
{
    const double* g[4];
    double w[4];
    const int nj = cf4_terms(st, c, GRP_DIM * NROT, g, w);
    for (int q = 0; q < NV; ++q) {
        double acc = w[0] * g[0][q];
        for (int m = 1; m < nj; ++m)
            acc += w[m] * g[m][q];
        ydst[VEC_IDX[q]] = ybase[VEC_IDX[q]] + h * acc;
    }
    if (nc == 0)
        return;
    for (int q = 0; q < NV; ++q) {
        double* out = Tdst + VEC_TIDX[q] * nc;
        const double* base = Tbase + VEC_TIDX[q] * nc;
        for (int col = 0; col < nc; ++col)
            out[col] = base[col];
        for (int j = 0; j < 4; ++j) {
            if (c[j] == 0.0)
                continue;
            const double wj = h * c[j];
            const double* src = st[j].dg + (GRP_DIM * NROT + q) * nc;
            for (int col = 0; col < nc; ++col)
                out[col] += wj * src[col];
        }
    }
}

/* every group field one Newton-Schulz step back onto the group (SO(3): R <- R (3 I - R^T R)/2) */
static void cf4_reorthogonalise(double* y)
{
    for (int r = 0; r < NROT; ++r)
        grp_reorthonormalise(y + ROT_OFF[r]);
}

/* 1 if n_steps < 0, nc is not in 0..NT or a column index cols[c] is out of range */
static int bad_cols(long n_steps, int nc, const int* cols)
{
    if (n_steps < 0 || nc < 0 || nc > NT)
        return 1;
    for (int c = 0; c < nc; ++c)
        if (cols[c] < 0 || cols[c] >= NT)
            return 1;
    return 0;
}

/* cf4_step with its first stage st[0] already evaluated at y (and Phi) */
static void cf4_step_from(const double* y, const double* Phi, double h, const double* P, int nc,
                          double* ynew, double* Phinew, cf4_stage* st, double* SJ)
{
    cf4_rot_factor(y, Phi, st, CF4_S2, h, nc, st[1].y, st[1].T);
    cf4_vec_update(y, Phi, st, CF4_S2, h, nc, st[1].y, st[1].T);
    cf4_eval(&st[1], P, nc, SJ);

    cf4_rot_factor(y, Phi, st, CF4_S3, h, nc, st[2].y, st[2].T);
    cf4_vec_update(y, Phi, st, CF4_S3, h, nc, st[2].y, st[2].T);
    cf4_eval(&st[2], P, nc, SJ);

    cf4_rot_factor(st[1].y, st[1].T, st, CF4_S4R, h, nc, st[3].y, st[3].T);
    cf4_vec_update(y, Phi, st, CF4_S4V, h, nc, st[3].y, st[3].T);
    cf4_eval(&st[3], P, nc, SJ);

    cf4_rot_factor(y, Phi, st, CF4_O1, h, nc, st[4].y, st[4].T);
    cf4_rot_factor(st[4].y, st[4].T, st, CF4_O2, h, nc, ynew, Phinew);
    cf4_vec_update(y, Phi, st, CF4_OV, h, nc, ynew, Phinew);
    cf4_reorthogonalise(ynew);
}

/* one step y -> ynew (and the NT x nc tangent Phi -> Phinew); st has 5 slots, SJ NG*NT */
static void cf4_step(const double* y, const double* Phi, double h, const double* P, int nc,
                     double* ynew, double* Phinew, cf4_stage* st, double* SJ)
{
    memcpy(st[0].y, y, sizeof(double) * N);
    if (nc)
        memcpy(st[0].T, Phi, sizeof(double) * NT * (size_t)nc);
    cf4_eval(&st[0], P, nc, SJ);
    cf4_step_from(y, Phi, h, P, nc, ynew, Phinew, st, SJ);
}

/* states[(n_steps+1)*N] (row 0 = y0); with nc > 0 the tangent of the
 * directions cols[0..nc-1]: stm (NT x nc, final) and stm_all
 * ((n_steps+1) x NT x nc) are optional (NULL).  Returns STATUS_OK, STATUS_BAD_ARGUMENTS if
 * n_steps < 0, nc is not in 0..NT or a column index is out of range, or
 * STATUS_LIMIT_SPENT once the run limit lim (optional, see lim_spent) is spent. */
static int cf4_run_cols(const double* y0, double h, long n_steps, const double* P, int nc,
                        const int* cols, double* states, double* stm, double* stm_all,
                        double* lim)
{
    if (bad_cols(n_steps, nc, cols))
        return STATUS_BAD_ARGUMENTS;
    const size_t tb = sizeof(double) * NT * (size_t)nc;
    cf4_stage st[5];
    double SJ[NG * NT], Phi[NT * NT], Phinew[NT * NT];
    memcpy(states, y0, sizeof(double) * N);
    memset(Phi, 0, tb);
    for (int c = 0; c < nc; ++c)
        Phi[cols[c] * nc + c] = 1.0;
    if (stm_all)
        memcpy(stm_all, Phi, tb);
    for (long k = 0; k < n_steps; ++k) {
        if (lim_spent(lim))
            return STATUS_LIMIT_SPENT;
        cf4_step(states + k * N, Phi, h, P, nc, states + (k + 1) * N, Phinew, st, SJ);
        if (nc) {
            memcpy(Phi, Phinew, tb);
            if (stm_all)
                memcpy(stm_all + (k + 1) * NT * nc, Phi, tb);
        }
    }
    if (stm)
        memcpy(stm, Phi, tb);
    return STATUS_OK;
}

/* states[(n_steps+1)*N] (row 0 = y0); stm (NT*NT, final) and stm_all
 * ((n_steps+1)*NT*NT) are optional (NULL); the full STM is computed if
 * either is given.  t0 is unused (the systems are autonomous) and kept for
 * non-autonomous systems.  Returns STATUS_OK, or STATUS_BAD_ARGUMENTS if n_steps < 0. */
static int cf4_run(const double* y0, double t0, double h, long n_steps, const double* P,
                   double* states, double* stm, double* stm_all)
{
    (void)t0;
    int all[NT];
    for (int c = 0; c < NT; ++c)
        all[c] = c;
    const int nc = (stm != 0 || stm_all != 0) ? NT : 0;
    return cf4_run_cols(y0, h, n_steps, P, nc, all, states, stm, stm_all, 0);
}
