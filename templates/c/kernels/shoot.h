/* Shooting kernel (templates/c/kernels/shoot.h): static C99, inlined verbatim into
 * the generated c_<name>.c of every system with one group element, at offset 0 (the
 * entries of y below GRP_NMAT are g), after kernels/cf4.h and kernels/rkmk.h (it
 * integrates with cf4_run_cols and rk_run_cols).  Everything it does with the group
 * goes through the seam of kernels/group_so3.h: the sizes GRP_DIM (the algebra) and
 * GRP_NMAT (a group element's matrix), and grp_exp, grp_log, grp_between,
 * grp_rmul_exp, grp_adjoint, grp_jr_inv, grp_jl_inv.  Besides what those need, the
 * including file provides <stdlib.h>; templates/c/system.c.jinja exports
 * shoot_residual, shoot_newton and shoot_solve as <name>_shoot_residual_p,
 * _newton_p, _solve_p. */

/* ------------------------------------------------------------------------
 * Multiple shooting on SO(3): the residual, its exact Jacobian, damped Newton
 * and chord iterations of sasaki.bvp (sasaki/bvp/shooting.py states the map
 * and is its reference implementation; the tests compare the two).  In C so
 * that a solve makes one call per level instead of tens of Python-level
 * iterations, each with a dozen small numpy operations.
 *
 * Problem (sasaki.bvp.shooting.Shooter, packed once per shooter):
 *   ip = [method (0 CF4, 1 RKMK8), M, k0, n_match, n_us, n_ms,
 *         u_state[n_us], u_triv[n_us], match_state[n_ms], match_triv[n_ms], rel]
 *   (rel: the residual norm, sh_norm)
 *   dp = [t_nodes[M+1], y0_known[N], R1[9], targets[n_match],
 *         E[n_us x k0], P[n_match x n_ms]]   (row-major)
 * The boundary conditions are linear in the jets: the start state is
 * y0_known with y0[u_state] += E u0, the end rows are P yend[match_state] -
 * targets (a plain problem has E = I and P = I; sasaki.bvp.problems).
 * Unknowns z (nz = k0 + (M-1) N): the unknown initial jets u0, then the M-1
 * interior node states.  Corrections dz
 * and residual rows (nu = k0 + (M-1) NT): u0, then per node (theta, dv) with
 * R_i <- R_i exp(hat(theta)).  Segment i ends at yend_i; its rows are
 *   interior: [vee log(R_{i+1}^T Rend_i), vend_i - v_{i+1}]
 *   last:     [vee log(R1^T Rend), P yend[match_state] - targets]
 * and the Jacobian composes the discrete flow's trivialised STM with
 * J_r^{-1}(x) at the segment end and -J_l^{-1}(x) at the next node.  (The
 * rotation R, 3 thetas and vee log of SO(3) stand for the group element, its
 * GRP_DIM algebra coordinates and grp_log.)
 * ------------------------------------------------------------------------ */

typedef struct {
    const double* P;
    int method, M, k0, nm, nus, nms, nz, nu;
    int rel; /* the residual norm: 0 |F|_inf, 1 scaled by the jets' size (sh_norm) */
    long steps;
    const int *u_state, *u_triv, *m_state, *m_triv;
    const double *t, *y0k, *R1, *tgt, *E, *Pm;
} sh_prob;

static int sh_parse(const double* P, const int* ip, const double* dp, long steps, sh_prob* p)
{
    p->P = P;
    p->method = ip[0];
    p->M = ip[1];
    p->k0 = ip[2];
    p->nm = ip[3];
    p->nus = ip[4];
    p->nms = ip[5];
    if (p->method < 0 || p->method > 1 || p->M < 1 || p->k0 < 1 || p->k0 > NT || p->nm < 0
        || GRP_DIM + p->nm != p->k0 || p->nus < 1 || p->nus > NT - GRP_DIM || p->nms < 0
        || p->nms > NT - GRP_DIM || steps < 1)
        return STATUS_BAD_ARGUMENTS;
    p->u_state = ip + 6;
    p->u_triv = p->u_state + p->nus;
    p->m_state = p->u_triv + p->nus;
    p->m_triv = p->m_state + p->nms;
    p->rel = p->m_triv[p->nms];
    if (p->rel < 0 || p->rel > 1)
        return STATUS_BAD_ARGUMENTS;
    for (int j = 0; j < p->nus; ++j)
        if (p->u_state[j] < GRP_NMAT || p->u_state[j] >= N || p->u_triv[j] < GRP_DIM
            || p->u_triv[j] >= NT)
            return STATUS_BAD_ARGUMENTS;
    for (int j = 0; j < p->nms; ++j)
        if (p->m_state[j] < GRP_NMAT || p->m_state[j] >= N || p->m_triv[j] < GRP_DIM
            || p->m_triv[j] >= NT)
            return STATUS_BAD_ARGUMENTS;
    p->t = dp;
    p->y0k = dp + p->M + 1;
    p->R1 = p->y0k + N;
    p->tgt = p->R1 + GRP_NMAT;
    p->E = p->tgt + p->nm;
    p->Pm = p->E + (size_t)p->nus * (size_t)p->k0;
    p->steps = steps;
    p->nz = p->k0 + (p->M - 1) * N;
    p->nu = p->k0 + (p->M - 1) * NT;
    return STATUS_OK;
}

static int sh_integrate(const sh_prob* p, const double* y, double h, int nc, const int* cols,
                        double* states, double* S)
{
    if (p->method == 1)
        return rk_run_cols(y, h, p->steps, p->P, nc, cols, states, S, 0);
    return cf4_run_cols(y, h, p->steps, p->P, nc, cols, states, S, 0, 0);
}

typedef struct {
    double* S;      /* NT x NT */
    double* Sf;     /* NT x NT */
    double* ystart; /* N */
} sh_work;

/* F (nu) at z and, with Jm != 0, the Jacobian (nu x nu, row-major); states
 * receives every segment's states (M (steps+1) N).  Returns 0, or 1 if F is
 * not finite. */
static int sh_residual(const sh_prob* p, const double* z, double* F, double* Jm, double* states,
                       sh_work* w)
{
    const int M = p->M, k0 = p->k0, nu = p->nu;
    const long ns = p->steps + 1;
    int allc[NT];
    for (int c = 0; c < NT; ++c)
        allc[c] = c;
    if (Jm)
        memset(Jm, 0, sizeof(double) * (size_t)nu * (size_t)nu);
    int row = 0;
    for (int i = 0; i < M; ++i) {
        const double* y;
        if (i == 0) {
            memcpy(w->ystart, p->y0k, sizeof(double) * N);
            for (int c = 0; c < p->nus; ++c)
                for (int j = 0; j < k0; ++j)
                    w->ystart[p->u_state[c]] += p->E[c * k0 + j] * z[j];
            y = w->ystart;
        } else {
            y = z + k0 + (i - 1) * N;
        }
        const double h = (p->t[i + 1] - p->t[i]) / (double)p->steps;
        double* st = states + (size_t)i * ns * N;
        /* the theta columns of a left-invariant flow are known (sasaki.bvp.kernel) */
        const int rot_cols = (i > 0 && RK_ROT_FREE) ? GRP_DIM : 0;
        int nc = 0;
        const int* cols = 0;
        if (Jm) {
            nc = i == 0 ? p->nus : NT - rot_cols;
            cols = i == 0 ? p->u_triv : allc + rot_cols;
        }
        sh_integrate(p, y, h, nc, cols, st, w->S);
        const double* ye = st + p->steps * N;
        const int last = i == M - 1;
        const double* Rref = last ? p->R1 : z + k0 + i * N;
        double Q[GRP_NMAT], x[GRP_DIM];
        grp_between(Rref, ye, Q);
        grp_log(Q, x);
        for (int q = 0; q < GRP_DIM; ++q)
            F[row + q] = x[q];
        const int nr = last ? GRP_DIM + p->nm : NT;
        if (last)
            for (int m = 0; m < p->nm; ++m) {
                double v = -p->tgt[m];
                for (int c = 0; c < p->nms; ++c)
                    v += p->Pm[m * p->nms + c] * ye[p->m_state[c]];
                F[row + GRP_DIM + m] = v;
            }
        else
            for (int q = 0; q < N - GRP_NMAT; ++q)
                F[row + GRP_DIM + q] = ye[GRP_NMAT + q] - Rref[GRP_NMAT + q];
        if (Jm) {
            const int ncs = i == 0 ? k0 : NT, col0 = i == 0 ? 0 : k0 + (i - 1) * NT;
            /* Sf: the segment's STM columns (NT x ncs); of u0 through E */
            if (i == 0)
                for (int k = 0; k < NT; ++k)
                    for (int c = 0; c < ncs; ++c) {
                        double v = 0.0;
                        for (int q = 0; q < nc; ++q)
                            v += w->S[k * nc + q] * p->E[q * k0 + c];
                        w->Sf[k * ncs + c] = v;
                    }
            else
                for (int k = 0; k < NT; ++k)
                    for (int c = 0; c < ncs; ++c)
                        w->Sf[k * ncs + c] = c < rot_cols ? 0.0 : w->S[k * nc + c - rot_cols];
            if (rot_cols) { /* theta block: Ad of Rend^{-1} R_start */
                double Qs[GRP_NMAT], Ad[GRP_DIM * GRP_DIM];
                grp_between(ye, y, Qs);
                grp_adjoint(Qs, Ad);
                for (int a = 0; a < GRP_DIM; ++a)
                    for (int b = 0; b < GRP_DIM; ++b)
                        w->Sf[a * ncs + b] = Ad[GRP_DIM * a + b];
            }
            double Ji[GRP_DIM * GRP_DIM];
            grp_jr_inv(x, Ji);
            for (int a = 0; a < GRP_DIM; ++a)
                for (int c = 0; c < ncs; ++c) {
                    /* left to right, as the written-out sum of three it stands for */
                    double v = Ji[GRP_DIM * a] * w->Sf[c];
                    for (int q = 1; q < GRP_DIM; ++q)
                        v += Ji[GRP_DIM * a + q] * w->Sf[q * ncs + c];
                    Jm[(size_t)(row + a) * nu + col0 + c] = v;
                }
            for (int m = 0; m < nr - GRP_DIM; ++m)
                for (int c = 0; c < ncs; ++c) {
                    double v;
                    if (last) {
                        v = 0.0;
                        for (int q = 0; q < p->nms; ++q)
                            v += p->Pm[m * p->nms + q] * w->Sf[p->m_triv[q] * ncs + c];
                    } else {
                        v = w->Sf[(GRP_DIM + m) * ncs + c];
                    }
                    Jm[(size_t)(row + GRP_DIM + m) * nu + col0 + c] = v;
                }
            if (!last) {
                const int c = k0 + i * NT;
                double Jl[GRP_DIM * GRP_DIM];
                grp_jl_inv(x, Jl);
                for (int a = 0; a < GRP_DIM; ++a)
                    for (int b = 0; b < GRP_DIM; ++b)
                        Jm[(size_t)(row + a) * nu + c + b] = -Jl[GRP_DIM * a + b];
                for (int q = 0; q < NT - GRP_DIM; ++q)
                    Jm[(size_t)(row + GRP_DIM + q) * nu + c + GRP_DIM + q] = -1.0;
            }
        }
        row += nr;
    }
    for (int q = 0; q < nu; ++q)
        if (!isfinite(F[q]))
            return 1;
    return 0;
}

static double sh_inf(const double* v, int n)
{
    double m = 0.0;
    for (int q = 0; q < n; ++q) {
        if (!isfinite(v[q]))
            return INFINITY;
        m = fabs(v[q]) > m ? fabs(v[q]) : m;
    }
    return m;
}

/* The residual norm of sasaki.bvp.shooting.Shooter.norm: |F|_inf, or (rel) each
 * jet row of a node's continuity block divided by max(1, |that jet at the node|_inf):
 * a relative test where the jets are large (the minimum command's W3, W4 reach
 * 1e3, and their rows' rounding floor then sits above an absolute 1e-10) */
static double sh_norm(const sh_prob* p, const double* z, const double* F)
{
    if (!p->rel)
        return sh_inf(F, p->nu);
    double m = 0.0;
    for (int i = 0; i + 1 < p->M; ++i) {
        const double* F_i = F + (size_t)i * NT;
        const double* v = z + p->k0 + (size_t)i * N + GRP_NMAT;
        for (int q = 0; q < GRP_DIM; ++q) {
            if (!isfinite(F_i[q]))
                return INFINITY;
            m = fabs(F_i[q]) > m ? fabs(F_i[q]) : m;
        }
        for (int f = 0; f < (NT - GRP_DIM) / GRP_DIM; ++f) {
            const double* vf = v + GRP_DIM * f;
            double s = 1.0;
            for (int q = 0; q < GRP_DIM; ++q)
                s = fabs(vf[q]) > s ? fabs(vf[q]) : s;
            for (int q = 0; q < GRP_DIM; ++q) {
                const double r = fabs(F_i[GRP_DIM + GRP_DIM * f + q]) / s;
                if (!isfinite(r))
                    return INFINITY;
                m = r > m ? r : m;
            }
        }
    }
    const double e = sh_inf(F + (size_t)(p->M - 1) * NT, p->k0);
    return e > m ? e : m;
}

static double sh_dot(const double* a, const double* b, int n)
{
    double s = 0.0;
    for (int q = 0; q < n; ++q)
        s += a[q] * b[q];
    return s;
}

/* out = z updated by alpha dz (rotations on the group) */
static void sh_apply(const sh_prob* p, const double* z, const double* dz, double alpha, double* out)
{
    for (int j = 0; j < p->k0; ++j)
        out[j] = z[j] + alpha * dz[j];
    for (int i = 0; i < p->M - 1; ++i) {
        const double* zi = z + p->k0 + i * N;
        const double* d = dz + p->k0 + i * NT;
        double* o = out + p->k0 + i * N;
        double a[GRP_DIM];
        for (int q = 0; q < GRP_DIM; ++q)
            a[q] = alpha * d[q];
        grp_rmul_exp(zi, a, o);
        for (int q = 0; q < N - GRP_NMAT; ++q)
            o[GRP_NMAT + q] = zi[GRP_NMAT + q] + alpha * d[GRP_DIM + q];
    }
}

static double sh_scale(const double* z, int nz)
{
    double m = 1.0;
    for (int q = 0; q < nz; ++q)
        m = fabs(z[q]) > m ? fabs(z[q]) : m;
    return m;
}

/* The band of the shooting Jacobian (sh_residual's blocks): segment i's rows
 * touch the columns of its start (u0 for i = 0, node i) and of node i + 1, so
 * row r's nonzeros lie in columns r - kl .. r + ku with kl = max(NT - 1,
 * 2 NT - k0 - 1) and ku = k0 + NT - 1 (both at most nu - 1). */
typedef struct {
    int n, kl, ku, w; /* w = 2 kl + ku + 1: a row's stored columns r - kl .. r + kl + ku */
} sh_band;

static sh_band sh_band_of(const sh_prob* p)
{
    sh_band b;
    b.n = p->nu;
    b.kl = NT - 1 > 2 * NT - p->k0 - 1 ? NT - 1 : 2 * NT - p->k0 - 1;
    b.ku = p->k0 + NT - 1;
    b.kl = b.kl < b.n - 1 ? b.kl : b.n - 1;
    b.ku = b.ku < b.n - 1 ? b.ku : b.n - 1;
    b.w = 2 * b.kl + b.ku + 1;
    return b;
}

#define SH_B(B, b, i, j) (B)[(size_t)(i) * (size_t)(b).w + (size_t)((j) - (i) + (b).kl)]

/* LU with partial pivoting of the dense row-major n x n Jm, in band storage B
 * (n x w, sh_band): the band is copied, then factored as LAPACK's dgbtf2 (row
 * interchanges of the U part; the multipliers stay where they were computed and
 * sh_lu_solve applies the interchanges as it goes).  The entries outside the band
 * are zero, so the pivots, multipliers and U are bit for bit those of dense
 * elimination with partial pivoting (the zeros only ever subtract 0); the cost is
 * n kl (kl + ku) instead of n^3 / 3.  Returns 1 if a pivot is 0. */
static int sh_lu(const double* Jm, sh_band b, double* B, int* piv)
{
    const int n = b.n;
    for (int i = 0; i < n; ++i) {
        const int lo = i - b.kl > 0 ? i - b.kl : 0, hi = i + b.ku < n - 1 ? i + b.ku : n - 1;
        double* row = B + (size_t)i * b.w;
        for (int c = 0; c < b.w; ++c)
            row[c] = 0.0;
        for (int j = lo; j <= hi; ++j)
            SH_B(B, b, i, j) = Jm[(size_t)i * n + j];
    }
    for (int k = 0; k < n; ++k) {
        const int iend = k + b.kl < n - 1 ? k + b.kl : n - 1;
        const int jend = k + b.kl + b.ku < n - 1 ? k + b.kl + b.ku : n - 1;
        int p = k;
        for (int i = k + 1; i <= iend; ++i)
            if (fabs(SH_B(B, b, i, k)) > fabs(SH_B(B, b, p, k)))
                p = i;
        piv[k] = p;
        if (SH_B(B, b, p, k) == 0.0)
            return 1;
        if (p != k)
            for (int j = k; j <= jend; ++j) {
                const double tmp = SH_B(B, b, k, j);
                SH_B(B, b, k, j) = SH_B(B, b, p, j);
                SH_B(B, b, p, j) = tmp;
            }
        const double inv = 1.0 / SH_B(B, b, k, k);
        for (int i = k + 1; i <= iend; ++i) {
            const double f = SH_B(B, b, i, k) * inv;
            SH_B(B, b, i, k) = f;
            if (f == 0.0)
                continue;
            for (int j = k + 1; j <= jend; ++j)
                SH_B(B, b, i, j) -= f * SH_B(B, b, k, j);
        }
    }
    return 0;
}

/* x = Jm^{-1} x from sh_lu's factors: each interchange, then that column's
 * multipliers (the order in which dense forward substitution subtracts them),
 * then back substitution in U */
static void sh_lu_solve(const double* B, sh_band b, const int* piv, double* x)
{
    const int n = b.n;
    for (int k = 0; k < n; ++k) {
        const double tmp = x[k];
        x[k] = x[piv[k]];
        x[piv[k]] = tmp;
        const int iend = k + b.kl < n - 1 ? k + b.kl : n - 1;
        for (int i = k + 1; i <= iend; ++i)
            x[i] -= SH_B(B, b, i, k) * x[k];
    }
    for (int i = n - 1; i >= 0; --i) {
        const int jend = i + b.kl + b.ku < n - 1 ? i + b.kl + b.ku : n - 1;
        for (int j = i + 1; j <= jend; ++j)
            x[i] -= SH_B(B, b, i, j) * x[j];
        x[i] /= SH_B(B, b, i, i);
    }
}

/* The residual F (nu) at z (nz) and, with Jm != 0, its Jacobian (nu x nu);
 * states: M (steps+1) N.  Returns 0, 1 (F not finite: the flag of sh_residual) or
 * STATUS_BAD_ARGUMENTS. */
static int shoot_residual(const double* P, const int* ip, const double* dp, long steps,
                          const double* z, double* F, double* Jm, double* states)
{
    sh_prob p;
    if (sh_parse(P, ip, dp, steps, &p))
        return STATUS_BAD_ARGUMENTS;
    double S[NT * NT], Sf[NT * NT], ys[N];
    sh_work w = {S, Sf, ys};
    return sh_residual(&p, z, F, Jm, states, &w);
}

/* accepted |F|_inf values and the best iterate seen, across the levels of a solve */
typedef struct {
    double* hist;
    int cap, n, nz;
    double* z_best;
    double* fn_best;
} sh_log_t;

static void sh_push(sh_log_t* L, double v)
{
    if (L->n < L->cap)
        L->hist[L->n] = v;
    ++L->n;
}

static void sh_best(sh_log_t* L, double v, const double* z)
{
    if (v < *L->fn_best) {
        *L->fn_best = v;
        memcpy(L->z_best, z, sizeof(double) * (size_t)L->nz);
    }
}

/* scratch of one Newton / chord run */
typedef struct {
    double *LU, *dz, *Ft, *trial; /* LU: sh_lu's band factors (nu x band.w) */
    int* piv;
    double* mem;
    sh_band band;
} sh_scratch;

static int sh_scratch_new(const sh_prob* p, sh_scratch* s)
{
    s->band = sh_band_of(p);
    const size_t nn = (size_t)p->nu * (size_t)s->band.w;
    s->mem = malloc(sizeof(double) * (nn + 2 * (size_t)p->nu + (size_t)p->nz));
    s->piv = malloc(sizeof(int) * (size_t)p->nu);
    if (!s->mem || !s->piv) {
        free(s->mem);
        free(s->piv);
        return STATUS_NO_MEMORY;
    }
    s->LU = s->mem;
    s->dz = s->LU + nn;
    s->Ft = s->dz + p->nu;
    s->trial = s->Ft + p->nu;
    return STATUS_OK;
}

static void sh_scratch_free(sh_scratch* s)
{
    free(s->mem);
    free(s->piv);
}

/* The Newton step sc->dz = -Jm^{-1} F from the LU factors of Jm in sc->LU; returns
 * |dz|_inf */
static double sh_step(sh_scratch* sc, const double* F, int nu)
{
    for (int q = 0; q < nu; ++q)
        sc->dz[q] = -F[q];
    sh_lu_solve(sc->LU, sc->band, sc->piv, sc->dz);
    return sh_inf(sc->dz, nu);
}

/* The last step of a converged run (|F(z)| <= tol and the step small): z <- z + dz,
 * with F and states at the new z; unless the new z's |F| is above tol (at a rounding
 * floor the noise of that step can raise it): z then stays, its F and states
 * recomputed, as sasaki.bvp.shooting.Shooter._final_step */
static void sh_final_step(const sh_prob* p, double* z, sh_scratch* sc, double* F,
                          double* states, double tol, sh_log_t* L, sh_work* w)
{
    sh_apply(p, z, sc->dz, 1.0, sc->trial);
    sh_residual(p, sc->trial, F, 0, states, w);
    const double ft = sh_norm(p, sc->trial, F);
    sh_push(L, ft);
    if (ft <= tol) {
        memcpy(z, sc->trial, sizeof(double) * (size_t)p->nz);
        return;
    }
    sh_residual(p, z, F, 0, states, w);
    sh_push(L, sh_norm(p, z, F));
}

/* Chord iterations with the fixed Jacobian Jm, as sasaki.bvp.shooting.Shooter.chord:
 * stops when a step does not halve |F|_inf (or, at rounding level |F| <= 1e3 tol,
 * more than quadruples it).  z: in/out (the last accepted iterate); F, states:
 * at the returned z.  Returns STATUS_OK (converged), STATUS_NOT_CONVERGED,
 * STATUS_NON_FINITE, STATUS_SINGULAR (Jm) or STATUS_NO_MEMORY. */
static int sh_chord(const sh_prob* p, double* z, const double* Jm, double* F, double* states,
                    double tol, double step_tol, int max_iter, sh_log_t* L, int* iters, sh_work* w)
{
    const int nu = p->nu, nz = p->nz;
    sh_scratch sc;
    if (sh_scratch_new(p, &sc))
        return STATUS_NO_MEMORY;
    int status = STATUS_NOT_CONVERGED, k;
    if (sh_lu(Jm, sc.band, sc.LU, sc.piv)) {
        *iters = 0;
        sh_scratch_free(&sc);
        return STATUS_SINGULAR;
    }
    sh_residual(p, z, F, 0, states, w);
    double fn = sh_norm(p, z, F);
    sh_push(L, fn);
    for (k = 0; k <= max_iter; ++k) {
        if (!isfinite(fn)) {
            status = STATUS_NON_FINITE;
            break;
        }
        const double dn = sh_step(&sc, F, nu);
        if (!isfinite(dn)) {
            status = STATUS_NON_FINITE;
            break;
        }
        if (fn <= tol && dn / sh_scale(z, nz) <= step_tol) {
            sh_final_step(p, z, &sc, F, states, tol, L, w);
            status = STATUS_OK;
            break;
        }
        if (k == max_iter)
            break;
        sh_apply(p, z, sc.dz, 1.0, sc.trial);
        sh_residual(p, sc.trial, sc.Ft, 0, states, w);
        const double ft = sh_norm(p, sc.trial, sc.Ft);
        sh_push(L, ft);
        if (!(ft <= 0.5 * fn || (fn <= 1e3 * tol && ft <= 4.0 * fn))) {
            sh_residual(p, z, F, 0, states, w); /* states of the returned z, not the trial */
            break;
        }
        memcpy(z, sc.trial, sizeof(double) * nz);
        memcpy(F, sc.Ft, sizeof(double) * nu);
        fn = ft;
        sh_best(L, fn, z);
    }
    *iters = k > max_iter ? max_iter : k;
    sh_scratch_free(&sc);
    return status;
}

/* Damped Newton, as sasaki.bvp.shooting.Shooter.newton: the exact Jacobian at each
 * iterate; backtracking on |F|_2 (halving down to 1/1024).  Once |F|_inf <= tol
 * (final_step = 1) the Newton step must also be <= step_tol max(1, |z|_inf), with
 * a fresh Jacobian; it is then applied.  final_step = 0 returns as soon as
 * |F|_inf <= tol.  Jm: the last Jacobian computed.  Returns STATUS_OK (converged),
 * STATUS_NOT_CONVERGED (max_iter), STATUS_LINE_SEARCH_FAILED (the caller may continue
 * with Levenberg-Marquardt), STATUS_NON_FINITE, STATUS_SINGULAR or STATUS_NO_MEMORY. */
static int sh_newton(const sh_prob* p, double* z, double* Jm, double* F, double* states,
                     double tol, double step_tol, int max_iter, int final_step, sh_log_t* L,
                     int* iters, sh_work* w)
{
    const int nu = p->nu, nz = p->nz;
    sh_scratch sc;
    if (sh_scratch_new(p, &sc))
        return STATUS_NO_MEMORY;
    int status = STATUS_NOT_CONVERGED, k = 0, fresh = 1;
    sh_residual(p, z, F, Jm, states, w);
    double fn = sh_norm(p, z, F);
    sh_push(L, fn);
    sh_best(L, fn, z);
    while (k < max_iter) {
        if (!isfinite(fn)) {
            status = STATUS_NON_FINITE;
            break;
        }
        if (fn <= tol && !final_step) {
            status = STATUS_OK;
            break;
        }
        if (!fresh && fn > tol) {
            sh_residual(p, z, F, Jm, states, w);
            fresh = 1;
        }
        if (sh_lu(Jm, sc.band, sc.LU, sc.piv)) {
            status = STATUS_SINGULAR;
            break;
        }
        const double dn = sh_step(&sc, F, nu);
        if (!isfinite(dn)) {
            status = STATUS_NON_FINITE;
            break;
        }
        if (fn <= tol) {
            if (dn / sh_scale(z, nz) <= step_tol) {
                sh_final_step(p, z, &sc, F, states, tol, L, w);
                status = STATUS_OK;
                break;
            }
            if (!fresh) {
                sh_residual(p, z, F, Jm, states, w);
                fresh = 1;
                continue;
            }
        }
        ++k;
        const double f2 = sh_dot(F, F, nu);
        double alpha = 1.0;
        int accepted = 0;
        while (alpha >= 1.0 / 1024) {
            sh_apply(p, z, sc.dz, alpha, sc.trial);
            const int bad = sh_residual(p, sc.trial, sc.Ft, 0, states, w);
            const double ft2 = bad ? INFINITY : sh_dot(sc.Ft, sc.Ft, nu);
            if (!bad && (ft2 <= (1.0 - 1e-4 * alpha) * f2 || (fn <= 1e3 * tol && ft2 <= 4.0 * f2))) {
                accepted = 1;
                break;
            }
            alpha *= 0.5;
        }
        if (!accepted) {
            sh_residual(p, z, F, 0, states, w); /* F and states of z again */
            status = STATUS_LINE_SEARCH_FAILED;
            break;
        }
        memcpy(z, sc.trial, sizeof(double) * nz);
        memcpy(F, sc.Ft, sizeof(double) * nu);
        fn = sh_norm(p, z, F);
        fresh = 0;
        sh_push(L, fn);
        sh_best(L, fn, z);
    }
    *iters = k;
    sh_scratch_free(&sc);
    return status;
}

/* Newton (mode 0, sh_newton) or chord (mode 1, sh_chord with the fixed Jm) from z
 * (updated in place) at this step count.  F (nu): the residual at the returned z;
 * states (M (steps+1) N): its segment states; hist: every accepted |F|_inf, at most
 * hist_cap; info = [number of hist entries, iterations]; z_best and fn_best (in/out):
 * the iterate with the smallest |F|_inf seen.  Returns the status of sh_newton /
 * sh_chord, or STATUS_BAD_ARGUMENTS. */
static int shoot_newton(const double* P, const int* ip, const double* dp, long steps,
                        int mode, double tol, double step_tol, int max_iter,
                        int final_step, double* z, double* Jm, double* F,
                        double* states, double* hist, int hist_cap, int* info,
                        double* z_best, double* fn_best)
{
    sh_prob p;
    if (sh_parse(P, ip, dp, steps, &p) || (mode != 0 && mode != 1) || max_iter < 0)
        return STATUS_BAD_ARGUMENTS;
    double S[NT * NT], Sf[NT * NT], ys[N];
    sh_work w = {S, Sf, ys};
    sh_log_t L = {hist, hist_cap, 0, p.nz, z_best, fn_best};
    int k = 0;
    const int status = mode == 0
        ? sh_newton(&p, z, Jm, F, states, tol, step_tol, max_iter, final_step, &L, &k, &w)
        : sh_chord(&p, z, Jm, F, states, tol, step_tol, max_iter, &L, &k, &w);
    info[0] = L.n;
    info[1] = k;
    return status;
}

/* One boundary-value solve at M segments, as sasaki.bvp.level.solve_level (final
 * level), in one call:
 *   1. Newton at n_c steps per segment to |F| <= coarse_tol (no step test);
 *   2. the residual at 2 n_c; the step count n from the order
 *      law e(n) = e(n_c) (n_c / n)^order, e(n_c) ~ |F_{2n_c} - F_{n_c}| 2^p/(2^p-1)
 *      (or n = n_fixed > 0), and a Newton step on the Richardson-extrapolated
 *      residual F + 2^p/(2^p-1) (F_{2n_c} - F) with J, the last Jacobian of step 1;
 *   3. chord iterations at n with J; if they stall, again with the Jacobian at
 *      2 n_c (4 n_c if n > 4 n_c); then exact Newton at n;
 *   4. verification: e(n) ~ |F_{n/2} - F_n| / (2^p - 1) <= int_tol, else n grows by
 *      the order law and 3 repeats (at most 6 rounds).
 * z: in/out; F and states (M (n+1) N, n <= n_cap) at the returned z; info =
 * [hist entries, iterations, n, exact-Newton rounds, failed step (1-4 as above)];
 * err: the estimate of step 4 (NaN with n_fixed).  Returns STATUS_OK; a status of
 * sh_newton / sh_chord (the failed step in info[4]); STATUS_UNVERIFIED (the
 * verification did not pass in 6 rounds); STATUS_STEPS_CAPPED (n would exceed n_cap);
 * STATUS_BAD_ARGUMENTS; STATUS_NO_MEMORY. */
static int shoot_solve(const double* P, const int* ip, const double* dp, long n_c,
                       long n_fixed, long n_cap, int order, double coarse_tol, double tol,
                       double step_tol, double int_tol, int max_iter, double* z, double* F,
                       double* states, double* hist, int hist_cap, int* info, double* err,
                       double* z_best, double* fn_best)
{
    sh_prob pc, pl;
    if (sh_parse(P, ip, dp, n_c, &pc) || order < 1 || n_cap < 2 * n_c || max_iter < 1)
        return STATUS_BAD_ARGUMENTS;
    const int nu = pc.nu, nz = pc.nz, M = pc.M;
    double S[NT * NT], Sf[NT * NT], ys[N];
    sh_work w = {S, Sf, ys};
    sh_log_t L = {hist, hist_cap, 0, nz, z_best, fn_best};
    const double rich = ldexp(1.0, order) - 1.0;
    long nscr = 4 * n_c > n_cap / 2 + 1 ? 4 * n_c : n_cap / 2 + 1;
    const sh_band band = sh_band_of(&pc);
    /* LU: the band factors, and later the updated z */
    const size_t nlu = (size_t)nu * band.w > (size_t)nz ? (size_t)nu * band.w : (size_t)nz;
    double* mem = malloc(sizeof(double) * ((size_t)M * (size_t)(nscr + 1) * N + (size_t)nu * nu + nlu
                                          + 3 * (size_t)nu));
    int* piv = malloc(sizeof(int) * (size_t)nu);
    if (!mem || !piv) {
        free(mem);
        free(piv);
        return STATUS_NO_MEMORY;
    }
    double *scr = mem, *J = scr + (size_t)M * (nscr + 1) * N, *LU = J + (size_t)nu * nu;
    double *F2 = LU + nlu, *Fh = F2 + nu, *dz = Fh + nu;
    int status, k = 0, iters = 0, exact = 0, failed = 0;
    long n = 0;
    *err = NAN;
    /* 1 */
    status = sh_newton(&pc, z, J, F, scr, coarse_tol, INFINITY, max_iter, 0, &L, &k, &w);
    iters += k;
    if (status) {
        failed = 1;
        goto done;
    }
    /* 2: J stays the coarse Newton's last Jacobian (at n_c, one step back) */
    pl = pc;
    pl.steps = 2 * n_c;
    sh_residual(&pl, z, F2, 0, scr, &w);
    if (n_fixed > 0) {
        n = n_fixed;
    } else {
        double ec = 0.0;
        if (pc.rel) {
            for (int q = 0; q < nu; ++q)
                dz[q] = F2[q] - F[q];
            ec = sh_norm(&pc, z, dz);
        } else {
            for (int q = 0; q < nu; ++q)
                ec = fmax(ec, fabs(F2[q] - F[q]));
        }
        ec *= (rich + 1.0) / rich;
        const double r = pow(ec / (0.5 * int_tol), 1.0 / order);
        n = (long)ceil(n_c * r);
        n = n < n_c ? n_c : n;
    }
    if (!sh_lu(J, band, LU, piv)) {
        for (int q = 0; q < nu; ++q)
            dz[q] = -(F[q] + (rich + 1.0) / rich * (F2[q] - F[q]));
        sh_lu_solve(LU, band, piv, dz);
        if (isfinite(sh_inf(dz, nu))) {
            sh_apply(&pc, z, dz, 1.0, LU); /* LU is free again: the updated z */
            memcpy(z, LU, sizeof(double) * nz);
        }
    }
    for (int round = 0; round < 6; ++round) {
        n += n % 2;
        if (n > n_cap) {
            status = STATUS_STEPS_CAPPED;
            goto done;
        }
        pl = pc;
        pl.steps = n;
        /* 3 */
        status = sh_chord(&pl, z, J, F, states, tol, step_tol, 8, &L, &k, &w);
        iters += k;
        if (status) {
            sh_prob pm = pc;
            pm.steps = (n > 4 * n_c ? 4 : 2) * n_c;
            sh_residual(&pm, z, Fh, J, scr, &w);
            status = sh_chord(&pl, z, J, F, states, tol, step_tol, 8, &L, &k, &w);
            iters += k;
        }
        if (status) {
            ++exact;
            status = sh_newton(&pl, z, J, F, states, tol, step_tol, max_iter, 1, &L, &k, &w);
            iters += k;
            if (status) {
                failed = 3;
                goto done;
            }
        }
        if (n_fixed > 0)
            goto done;
        /* 4 */
        sh_prob ph = pc;
        ph.steps = n / 2;
        sh_residual(&ph, z, Fh, 0, scr, &w);
        double e = 0.0;
        if (ph.rel) {
            for (int q = 0; q < nu; ++q)
                Fh[q] -= F[q];
            e = sh_norm(&ph, z, Fh);
        } else {
            for (int q = 0; q < nu; ++q)
                e = fmax(e, fabs(Fh[q] - F[q]));
        }
        e /= rich;
        *err = e;
        if (e <= int_tol)
            goto done;
        const double g = pow(e / (0.5 * int_tol), 1.0 / order);
        n = (long)ceil(n * (g > 1.25 ? g : 1.25));
    }
    status = STATUS_UNVERIFIED;
    failed = 4;
done:
    info[0] = L.n;
    info[1] = iters;
    info[2] = (int)n;
    info[3] = exact;
    info[4] = failed;
    free(mem);
    free(piv);
    return status;
}
