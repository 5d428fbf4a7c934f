/* Switch-located CF4 (templates/c/kernels/located.h): static C99, inlined after
 * kernels/cf4.h into the generated c_<name>.c of every system with the output M_raw
 * (the closed loops of sasaki.tracking, on every group).  The including file provides,
 * besides what cf4.h needs, NM (the entries of M_raw: 3 on SO(3), 6 on SE(3)) and
 * eval_stage_switch(y, P, out[NG + NM]): the stage map, then M_raw (the generated
 * function stage_switch of sasaki.derive.codegen.core).  The steps are cf4.h's, on
 * all the system's group fields (an SE(3) loop's g and g_d alike).
 *
 * The closed loop's command is the radial projection of M_raw onto the ball
 * |M|_2 <= M_max, so its field is only Lipschitz where |M_raw|_2 crosses M_max,
 * and a fixed step straddling the crossing loses the method's order (first to
 * second order in h on the paper's scenario).  Each step whose end points lie on
 * different sides of g(y) = |M_raw(y)|^2 - M_max^2 = 0 is therefore redone as
 * two steps, to the switch and from it, with the switch at the step fraction
 * theta where g(step(y_k, theta h)) = 0, found by Brent's method.  Both parts
 * then see a smooth field and the run stays fourth order.  This is the loop of
 * sasaki.tracking._integrate_located (its reference, with scipy's brentq),
 * moved here so that a tracking run is one call: it made a sweep point's
 * Python overhead about a third of its integration.
 *
 * The end point of a step is the first stage of the next, so g is read off that
 * stage's evaluation (eval_stage_switch), which the next step then uses as its
 * first stage (cf4_step_from): no evaluation of the outputs per step.  Their
 * code and the stage map's, about 8 and 16 KiB, crowded a 32 KiB instruction
 * cache; without them a paper run is 11 % (quintic) and 22 % (cubic) faster.
 * M_raw there is the same reduced expression of the one CSE pass as in
 * eval_outputs, so g is bit for bit what the outputs give.
 * ------------------------------------------------------------------------ */

/* g(y) = |M_raw|^2 - M_max^2; the stage map at y into stage (NG entries) unless NULL */
static double lc_g(const double* y, const double* P, double M_max, double* stage)
{
    double out[NG + NM];
    eval_stage_switch(y, P, out);
    if (stage)
        memcpy(stage, out, sizeof(double) * NG);
    const double* m = out + NG;
    /* summed left to right from m[0]^2 (on SO(3) the rounding of m0^2 + m1^2 + m2^2) */
    double s = m[0] * m[0];
    for (int i = 1; i < NM; ++i)
        s += m[i] * m[i];
    return s - M_max * M_max;
}

/* one CF4 step of dt from y (no tangents) */
static void lc_step(const double* y, double dt, const double* P, double* ynew, cf4_stage* st,
                    double* SJ)
{
    cf4_step(y, 0, dt, P, 0, ynew, 0, st, SJ);
}

/* the root in (0, 1) of f(theta) = g(step(y, theta h)), given f(0) = fa, f(1) = fb of
 * opposite signs: Brent's method (inverse quadratic interpolation, secant and
 * bisection), stopped at |step| <= (XTOL + RTOL |theta|) / 2 as scipy's brentq
 * with xtol = 1e-14, rtol = 1e-15 */
static double lc_brent(const double* y, double h, const double* P, double M_max, double fa,
                       double fb, cf4_stage* st, double* SJ)
{
    const double XTOL = 1e-14, RTOL = 1e-15;
    double ynew[N];
    double a = 0.0, b = 1.0, c = 0.0, fc = fa, d = 1.0, e = 1.0;
    for (int it = 0; it < 100; ++it) {
        if ((fb > 0.0) == (fc > 0.0)) { /* keep the root between b and c */
            c = a;
            fc = fa;
            d = e = b - a;
        }
        if (fabs(fc) < fabs(fb)) {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        const double tol = 0.5 * (XTOL + RTOL * fabs(b));
        const double m = 0.5 * (c - b);
        if (fb == 0.0 || fabs(m) <= tol)
            return b;
        if (fabs(e) >= tol && fabs(fa) > fabs(fb)) {
            double p, q, s = fb / fa;
            if (a == c) { /* secant */
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else { /* inverse quadratic interpolation */
                const double qa = fa / fc, r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if (p > 0.0)
                q = -q;
            else
                p = -p;
            if (2.0 * p < fmin(3.0 * m * q - fabs(tol * q), fabs(e * q))) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += fabs(d) > tol ? d : (m > 0.0 ? tol : -tol);
        lc_step(y, b * h, P, ynew, st, SJ);
        fb = lc_g(ynew, P, M_max, 0);
    }
    return b;
}

/* CF4 states[(n_steps+1)*N] (row 0 = y0) of step h with every crossing of
 * |M_raw|_2 = M_max located (M_max finite, > 0); events[0 ..] receive the switch
 * times in steps (k + theta for the step from k).  Returns the number of
 * switches, STATUS_BAD_ARGUMENTS if n_steps < 0, STATUS_SWITCHES_FULL on reaching a
 * switch beyond max_events (the states after it are then not computed), or
 * STATUS_LIMIT_SPENT once the run
 * limit lim (optional, cf4.h's lim_spent) is spent.  A non-finite g never counts as
 * a crossing (the caller checks the states).  st[0] always holds the first
 * stage of the next step, evaluated with its g. */
static int cf4_located(const double* y0, double h, long n_steps, const double* P, double M_max,
                       double* states, double* events, int max_events, double* lim)
{
    if (n_steps < 0)
        return STATUS_BAD_ARGUMENTS;
    cf4_stage st[5];
    double SJ[NG * NT], ye[N];
    memcpy(states, y0, sizeof(double) * N);
    memcpy(st[0].y, y0, sizeof(double) * N);
    double g0 = lc_g(y0, P, M_max, st[0].g);
    int ne = 0;
    for (long k = 0; k < n_steps; ++k) {
        if (lim_spent(lim))
            return STATUS_LIMIT_SPENT;
        const double* yk = states + k * N;
        double* y1 = states + (k + 1) * N;
        cf4_step_from(yk, 0, h, P, 0, y1, 0, st, SJ);
        double g1 = lc_g(y1, P, M_max, st[0].g);
        if (isfinite(g0) && isfinite(g1) && (g1 > 0.0) != (g0 > 0.0)) {
            if (ne >= max_events)
                return STATUS_SWITCHES_FULL;
            const double theta = lc_brent(yk, h, P, M_max, g0, g1, st, SJ);
            lc_step(yk, theta * h, P, ye, st, SJ);
            lc_step(ye, (1.0 - theta) * h, P, y1, st, SJ);
            events[ne++] = (double)k + theta;
            g1 = lc_g(y1, P, M_max, st[0].g);
        }
        memcpy(st[0].y, y1, sizeof(double) * N);
        g0 = g1;
    }
    return ne;
}
