/* Hand-written rhs of the Riemannian cubic on SE(3) for a general
 * left-invariant metric, by the structured recursion: the baseline the
 * generated se3_cubic is timed against (benchmarks/bench_handwritten.py) and
 * checked against (tests/test_handwritten_se3.py).
 *
 * Same layout, parameters and equations as the generated se3_cubic
 * (sasaki.layouts; derive/lie/systems.py; generated/equations_se3.md):
 *   y = [g row-major (16), W0 (6), W1 (6), W2 (6)], twists (omega, v);
 *   P = [I row-major (36), Iinv row-major (36)], both symmetric;
 *   g'  = g hat(W0)
 *   W0' = W1 - nabla(W0, W0)
 *   W1' = W2 - nabla(W0, W1)
 *   W2' = R(W0, W1) W0 - nabla(W0, W2)
 * with [x, y] = (wx x wy, wx x vy + vx x wy),
 *   nabla(a, b) = 1/2 ([a, b] - Iinv (ad_a^T I b + ad_b^T I a)),
 *   R(a, b) c   = nabla(a, nabla(b, c)) - nabla(b, nabla(a, c)) - nabla([a, b], c).
 *
 * Honest optimisation: everything inlined, I applied once per vector (each
 * I x is computed once and reused by every nabla reading x), symmetric I and
 * Iinv read from their upper triangles, ad^T never formed as a matrix,
 * nabla(x, x) = -Iinv ad_x^T I x (the bracket vanishes), nabla(W0, W1) and
 * nabla(W1, W0) from one Iinv product (they differ by the bracket), no
 * allocation.
 * Compiled with sasaki.c_source.DEFAULT_CFLAGS (no -ffast-math).
 */

typedef struct { double v[6], Iv[6]; } hs_vec; /* a twist with I applied */

/* inlined into the rhs, so that the a == b and with_I tests fold away */
#if defined(__GNUC__)
#define HS_INLINE static inline __attribute__((always_inline))
#else
#define HS_INLINE static inline
#endif

HS_INLINE void hs_cross(const double* a, const double* b, double* o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* o = S x, S symmetric 6 x 6 row-major: reads the upper triangle (21 entries) */
HS_INLINE void hs_symmv(const double* S, const double* x, double* o)
{
    o[0] = S[0] * x[0] + S[1] * x[1] + S[2] * x[2] + S[3] * x[3] + S[4] * x[4] + S[5] * x[5];
    o[1] = S[1] * x[0] + S[7] * x[1] + S[8] * x[2] + S[9] * x[3] + S[10] * x[4] + S[11] * x[5];
    o[2] = S[2] * x[0] + S[8] * x[1] + S[14] * x[2] + S[15] * x[3] + S[16] * x[4] + S[17] * x[5];
    o[3] = S[3] * x[0] + S[9] * x[1] + S[15] * x[2] + S[21] * x[3] + S[22] * x[4] + S[23] * x[5];
    o[4] = S[4] * x[0] + S[10] * x[1] + S[16] * x[2] + S[22] * x[3] + S[28] * x[4] + S[29] * x[5];
    o[5] = S[5] * x[0] + S[11] * x[1] + S[17] * x[2] + S[23] * x[3] + S[29] * x[4] + S[35] * x[5];
}

/* o = [a, b] = (wa x wb, wa x vb + va x wb) */
HS_INLINE void hs_bracket(const double* a, const double* b, double* o)
{
    double t[3];
    hs_cross(a, b, o);
    hs_cross(a, b + 3, o + 3);
    hs_cross(a + 3, b, t);
    o[3] += t[0];
    o[4] += t[1];
    o[5] += t[2];
}

/* o += ad_x^T z = (z_w x wx + z_v x vx, z_v x wx) */
HS_INLINE void hs_adT_add(const double* x, const double* z, double* o)
{
    o[0] += z[1] * x[2] - z[2] * x[1] + z[4] * x[5] - z[5] * x[4];
    o[1] += z[2] * x[0] - z[0] * x[2] + z[5] * x[3] - z[3] * x[5];
    o[2] += z[0] * x[1] - z[1] * x[0] + z[3] * x[4] - z[4] * x[3];
    o[3] += z[4] * x[2] - z[5] * x[1];
    o[4] += z[5] * x[0] - z[3] * x[2];
    o[5] += z[3] * x[1] - z[4] * x[0];
}

/* o = ad_x^T z, as hs_adT_add */
HS_INLINE void hs_adT(const double* x, const double* z, double* o)
{
    o[0] = z[1] * x[2] - z[2] * x[1] + z[4] * x[5] - z[5] * x[4];
    o[1] = z[2] * x[0] - z[0] * x[2] + z[5] * x[3] - z[3] * x[5];
    o[2] = z[0] * x[1] - z[1] * x[0] + z[3] * x[4] - z[4] * x[3];
    o[3] = z[4] * x[2] - z[5] * x[1];
    o[4] = z[5] * x[0] - z[3] * x[2];
    o[5] = z[3] * x[1] - z[4] * x[0];
}

/* o->v = nabla(a, b); o->Iv = I o->v when with_I */
HS_INLINE void hs_nabla(const double* I, const double* Iinv, const hs_vec* a,
                        const hs_vec* b, hs_vec* o, int with_I)
{
    double br[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}, s[6], t[6];
    hs_adT(a->v, b->Iv, s);
    if (a == b) {
        for (int q = 0; q < 6; ++q)
            s[q] += s[q];
    } else {
        hs_adT_add(b->v, a->Iv, s);
        hs_bracket(a->v, b->v, br);
    }
    hs_symmv(Iinv, s, t);
    for (int q = 0; q < 6; ++q)
        o->v[q] = 0.5 * (br[q] - t[q]);
    if (with_I)
        hs_symmv(I, o->v, o->Iv);
}

/* nabla(a, b) and nabla(b, a) together: they share Iinv (ad_a^T I b + ad_b^T I a)
 * and their brackets differ in sign; o->v = nabla(a, b), r = nabla(b, a) with I r */
HS_INLINE void hs_nabla_pair(const double* I, const double* Iinv, const hs_vec* a,
                             const hs_vec* b, double* o, hs_vec* r)
{
    double br[6], s[6], t[6];
    hs_adT(a->v, b->Iv, s);
    hs_adT_add(b->v, a->Iv, s);
    hs_bracket(a->v, b->v, br);
    hs_symmv(Iinv, s, t);
    for (int q = 0; q < 6; ++q) {
        o[q] = 0.5 * (br[q] - t[q]);
        r->v[q] = 0.5 * (-br[q] - t[q]);
    }
    hs_symmv(I, r->v, r->Iv);
}

void handwritten_se3_cubic_rhs(const double* restrict y, const double* restrict P,
                               double* restrict out)
{
    const double* I = P;
    const double* Iinv = P + 36;
    hs_vec W[3];
    for (int k = 0; k < 3; ++k) {
        for (int q = 0; q < 6; ++q)
            W[k].v[q] = y[16 + 6 * k + q];
        hs_symmv(I, W[k].v, W[k].Iv);
    }
    const double* w = W[0].v;
    /* g' = g hat(W0), all four rows */
    for (int i = 0; i < 4; ++i) {
        const double* r = y + 4 * i;
        hs_cross(r, w, out + 4 * i);
        out[4 * i + 3] = r[0] * w[3] + r[1] * w[4] + r[2] * w[5];
    }
    hs_vec n00, n02, n10, ab, x, z, u;
    double n01[6];
    hs_nabla(I, Iinv, &W[0], &W[0], &n00, 1);
    hs_nabla_pair(I, Iinv, &W[0], &W[1], n01, &n10);
    hs_nabla(I, Iinv, &W[0], &W[2], &n02, 0);
    /* R(W0, W1) W0 = nabla(W0, nabla(W1, W0)) - nabla(W1, nabla(W0, W0)) - nabla([W0, W1], W0) */
    hs_nabla(I, Iinv, &W[0], &n10, &x, 0);
    hs_nabla(I, Iinv, &W[1], &n00, &z, 0);
    hs_bracket(W[0].v, W[1].v, ab.v);
    hs_symmv(I, ab.v, ab.Iv);
    hs_nabla(I, Iinv, &ab, &W[0], &u, 0);
    for (int q = 0; q < 6; ++q) {
        out[16 + q] = W[1].v[q] - n00.v[q];
        out[22 + q] = W[2].v[q] - n01[q];
        out[28 + q] = x.v[q] - z.v[q] - u.v[q] - n02.v[q];
    }
}
