/* Hand-written rhs of the Riemannian quintic in tension on SO(3), by the
 * structured recursion (the baseline of benchmarks/bench_rhs.py).
 *
 * Same layout, parameters and equations as the generated quintic_tension
 * (sasaki.layouts: y = [R row-major (9), W0, W1, W2, W3, W4]; P = [J (9),
 * Jinv (9), eps1, eps2]):
 *   R'  = R hat(W0)
 *   Wk' = W(k+1) - nabla(W0, Wk),  k = 0..3
 *   W4' = -nabla(W0, W4) - R(W1, W2) W0 - R(W3, W0) W0
 *         + eps2^2 (W3 + R(W1, W0) W0) - eps1^2 W1
 * with nabla(a, b) = 1/2 (a x b - Jinv (Ja x b + Jb x a)) and
 * R(a, b) c = nabla(a, nabla(b, c)) - nabla(b, nabla(a, c)) - nabla(a x b, c).
 *
 * Honest optimisation: everything inlined, J applied once per vector (the
 * products J Wk are computed once and reused by every nabla), symmetric J and
 * Jinv exploited (6 distinct entries each), no allocation.  General SPD J.
 */
#include <string.h>

typedef struct { double v[3], Jv[3]; } hq_vec; /* a vector with J applied */

static inline void hq_cross(const double* a, const double* b, double* o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static inline void hq_symmv(const double* S, const double* v, double* o)
{
    /* S symmetric, row-major; reads the upper triangle */
    o[0] = S[0] * v[0] + S[1] * v[1] + S[2] * v[2];
    o[1] = S[1] * v[0] + S[4] * v[1] + S[5] * v[2];
    o[2] = S[2] * v[0] + S[5] * v[1] + S[8] * v[2];
}

static inline void hq_make(const double* J, const double* v, hq_vec* o)
{
    o->v[0] = v[0];
    o->v[1] = v[1];
    o->v[2] = v[2];
    hq_symmv(J, v, o->Jv);
}

/* o = nabla(a, b), returned with J applied */
static inline void hq_nabla(const double* J, const double* Jinv, const hq_vec* a, const hq_vec* b,
                            hq_vec* o)
{
    double ab[3], c1[3], c2[3], s[3], t[3];
    hq_cross(a->v, b->v, ab);
    hq_cross(a->Jv, b->v, c1);
    hq_cross(b->Jv, a->v, c2);
    s[0] = c1[0] + c2[0];
    s[1] = c1[1] + c2[1];
    s[2] = c1[2] + c2[2];
    hq_symmv(Jinv, s, t);
    o->v[0] = 0.5 * (ab[0] - t[0]);
    o->v[1] = 0.5 * (ab[1] - t[1]);
    o->v[2] = 0.5 * (ab[2] - t[2]);
    hq_symmv(J, o->v, o->Jv);
}

/* o = R(a, b) c, given nabla(b, c) and nabla(a, c) */
static inline void hq_curv(const double* J, const double* Jinv, const hq_vec* a, const hq_vec* b,
                           const hq_vec* c, double* o)
{
    hq_vec nbc, nac, x, y, z, ab;
    hq_nabla(J, Jinv, b, c, &nbc);
    hq_nabla(J, Jinv, a, c, &nac);
    hq_nabla(J, Jinv, a, &nbc, &x);
    hq_nabla(J, Jinv, b, &nac, &y);
    hq_cross(a->v, b->v, ab.v);
    hq_symmv(J, ab.v, ab.Jv);
    hq_nabla(J, Jinv, &ab, c, &z);
    o[0] = x.v[0] - y.v[0] - z.v[0];
    o[1] = x.v[1] - y.v[1] - z.v[1];
    o[2] = x.v[2] - y.v[2] - z.v[2];
}

void handwritten_quintic_rhs(const double* restrict y, const double* restrict P,
                             double* restrict out)
{
    const double* J = P;
    const double* Jinv = P + 9;
    const double e1 = P[18], e2 = P[19];
    const double* R = y;
    hq_vec W[5];
    for (int k = 0; k < 5; ++k)
        hq_make(J, y + 9 + 3 * k, &W[k]);
    const double* w = W[0].v;
    /* R' = R hat(w) */
    for (int i = 0; i < 3; ++i) {
        const double* r = R + 3 * i;
        out[3 * i + 0] = r[1] * w[2] - r[2] * w[1];
        out[3 * i + 1] = r[2] * w[0] - r[0] * w[2];
        out[3 * i + 2] = r[0] * w[1] - r[1] * w[0];
    }
    hq_vec nb;
    for (int k = 0; k < 4; ++k) {
        hq_nabla(J, Jinv, &W[0], &W[k], &nb);
        for (int q = 0; q < 3; ++q)
            out[9 + 3 * k + q] = W[k + 1].v[q] - nb.v[q];
    }
    double r12[3], r30[3], r10[3];
    hq_nabla(J, Jinv, &W[0], &W[4], &nb);
    hq_curv(J, Jinv, &W[1], &W[2], &W[0], r12);
    hq_curv(J, Jinv, &W[3], &W[0], &W[0], r30);
    hq_curv(J, Jinv, &W[1], &W[0], &W[0], r10);
    const double e22 = e2 * e2, e12 = e1 * e1;
    for (int q = 0; q < 3; ++q)
        out[21 + q] = -nb.v[q] - r12[q] - r30[q] + e22 * (W[3].v[q] + r10[q]) - e12 * W[1].v[q];
}
