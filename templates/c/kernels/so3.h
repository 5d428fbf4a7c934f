/* The SO(3) primitives (templates/c/kernels/so3.h): static C99, inlined verbatim into
 * every generated c_<name>.c of a group built on rotations (SO(3) and SE(3)) by
 * templates/c/system.c.jinja, ahead of its group header (kernels/group_so3.h,
 * kernels/group_se3.h); the including file provides <math.h> and <string.h>.  Their
 * Python twin is sasaki/so3.py: the exponential's coefficients shared with the right
 * Jacobian, 3 x 3 products, the logarithm with its near-pi branch, J_r^{-1}'s
 * coefficient and its derivative, one Newton-Schulz step.  Every matrix is
 * row-major. */

/* sum_k (-1)^k t2^k / (2k+m)!, k = 0..7, for t2 < 0.25 (truncation < 1e-19),
 * k = 0..3 below t2 = 1e-3 (truncation < t2^4 / 9! < 3e-18; a CF4 step's
 * angles are mostly there): Horner with the constant ratios
 * 1/((2k+m-1)(2k+m)), no divisions */
static const double SO3_RATIO[3][8] = {
    {0.0, 1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0, 1.0 / 110.0, 1.0 / 156.0, 1.0 / 210.0},
    {0.0, 1.0 / 12.0, 1.0 / 30.0, 1.0 / 56.0, 1.0 / 90.0, 1.0 / 132.0, 1.0 / 182.0, 1.0 / 240.0},
    {0.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0, 1.0 / 110.0, 1.0 / 156.0, 1.0 / 210.0, 1.0 / 272.0},
};
static const double SO3_FACT[3] = {1.0, 0.5, 1.0 / 6.0};

static double so3_series(double t2, int m)
{
    const double* q = SO3_RATIO[m - 1];
    if (t2 < 1e-3) { /* the loop below from k = 3, written out */
        double r = 1.0 - t2 * q[3];
        r = 1.0 - t2 * q[2] * r;
        r = 1.0 - t2 * q[1] * r;
        return r * SO3_FACT[m - 1];
    }
    double r = 1.0;
    for (int k = 7; k >= 1; --k)
        r = 1.0 - t2 * q[k] * r;
    return r * SO3_FACT[m - 1];
}

/* s1 = sin t / t, s2 = (1 - cos t)/t^2, s3 = (t - sin t)/t^3, t = |a|;
 * s3 (for the right Jacobian only) may be NULL */
static void so3_coeffs(const double* a, double* s1, double* s2, double* s3)
{
    const double t2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    if (t2 < 0.25) {
        *s1 = so3_series(t2, 1);
        *s2 = so3_series(t2, 2);
        if (s3)
            *s3 = so3_series(t2, 3);
    } else {
        const double t = sqrt(t2), s = sin(t), sh = sin(0.5 * t) / (0.5 * t);
        *s1 = s / t;
        *s2 = 0.5 * sh * sh;
        if (s3)
            *s3 = (t - s) / (t2 * t);
    }
}

/* C = A B, 3 x 3 row-major, C[3i+k] = A[3i] B[k] + A[3i+1] B[3+k] + A[3i+2] B[6+k]
 * (written out: at -O2 the loops cost as much as the products); C may not alias */
static void so3_mul(const double* A, const double* B, double* C)
{
    C[0] = A[0] * B[0] + A[1] * B[3] + A[2] * B[6];
    C[1] = A[0] * B[1] + A[1] * B[4] + A[2] * B[7];
    C[2] = A[0] * B[2] + A[1] * B[5] + A[2] * B[8];
    C[3] = A[3] * B[0] + A[4] * B[3] + A[5] * B[6];
    C[4] = A[3] * B[1] + A[4] * B[4] + A[5] * B[7];
    C[5] = A[3] * B[2] + A[4] * B[5] + A[5] * B[8];
    C[6] = A[6] * B[0] + A[7] * B[3] + A[8] * B[6];
    C[7] = A[6] * B[1] + A[7] * B[4] + A[8] * B[7];
    C[8] = A[6] * B[2] + A[7] * B[5] + A[8] * B[8];
}

/* E = exp(hat(a)) = cos t I + s1 hat(a) + s2 a a^T (row-major) */
static void so3_exp(const double* a, double s1, double s2, double* E)
{
    const double t2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    const double c = 1.0 - s2 * t2;
    E[0] = c + s2 * a[0] * a[0];
    E[1] = -s1 * a[2] + s2 * a[0] * a[1];
    E[2] = s1 * a[1] + s2 * a[0] * a[2];
    E[3] = s1 * a[2] + s2 * a[1] * a[0];
    E[4] = c + s2 * a[1] * a[1];
    E[5] = -s1 * a[0] + s2 * a[1] * a[2];
    E[6] = -s1 * a[1] + s2 * a[2] * a[0];
    E[7] = s1 * a[0] + s2 * a[2] * a[1];
    E[8] = c + s2 * a[2] * a[2];
}

/* Jr(a) = I - s2 hat(a) + s3 hat(a)^2 = (1 - s3 t2) I - s2 hat(a) + s3 a a^T */
static void so3_jr(const double* a, double s2, double s3, double* Jr)
{
    const double t2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    const double c = 1.0 - s3 * t2;
    Jr[0] = c + s3 * a[0] * a[0];
    Jr[1] = s2 * a[2] + s3 * a[0] * a[1];
    Jr[2] = -s2 * a[1] + s3 * a[0] * a[2];
    Jr[3] = -s2 * a[2] + s3 * a[1] * a[0];
    Jr[4] = c + s3 * a[1] * a[1];
    Jr[5] = s2 * a[0] + s3 * a[1] * a[2];
    Jr[6] = s2 * a[1] + s3 * a[2] * a[0];
    Jr[7] = -s2 * a[0] + s3 * a[2] * a[1];
    Jr[8] = c + s3 * a[2] * a[2];
}

/* d(s) = 1/s - cot(t/2)/(2t) = sum_{n>=1} |B_2n|/(2n)! s^(n-1):
 * |B_2n|/(2n)!, n = 1..12: for s < 1 the truncation is below 1e-19 relative */
static const double SO3_JRINV_D[12] = {
    0.08333333333333333, 0.001388888888888889, 3.306878306878307e-05,
    8.267195767195768e-07, 2.08767569878681e-08, 5.284190138687493e-10,
    1.3382536530684679e-11, 3.3896802963225827e-13, 8.586062056277845e-15,
    2.174868698558062e-16, 5.5090028283602295e-18, 1.3954464685812522e-19,
};

/* d(s) and d'(s) of J_r(u)^{-1} = I + hat(u)/2 + d(s) hat(u)^2, s = |u|^2
 * (kernels/rkmk.h states the map); the closed form only for s >= 1,
 * where its cancellation costs at most 3 digits of d' */
static void so3_jrinv_d(double s, double* d, double* dd)
{
    if (s < 1.0) {
        double p = SO3_JRINV_D[11], q = 11.0 * SO3_JRINV_D[11];
        for (int k = 10; k >= 0; --k)
            p = SO3_JRINV_D[k] + s * p;
        for (int k = 10; k >= 1; --k)
            q = k * SO3_JRINV_D[k] + s * q;
        *d = p;
        *dd = q;
    } else {
        const double t = sqrt(s), sn = sin(t), cm = 1.0 - cos(t);
        const double cot_h = sn / cm, csc2_h = 2.0 / cm; /* cot(t/2), csc(t/2)^2 */
        *d = 1.0 / s - cot_h / (2.0 * t);
        *dd = (-2.0 / (s * t) + cot_h / (2.0 * s) + csc2_h / (4.0 * t)) / (2.0 * t);
    }
}

/* vee log(Q) of a rotation: atan2 of the skew part's norm against the trace
 * everywhere; near pi (cos < -0.7, where the skew part vanishes) the axis
 * from the largest column of the symmetric part, signed by the skew part */
static void so3_log(const double* Q, double* x)
{
    double c = 0.5 * (Q[0] + Q[4] + Q[8] - 1.0);
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    const double w[3] = {0.5 * (Q[7] - Q[5]), 0.5 * (Q[2] - Q[6]), 0.5 * (Q[3] - Q[1])};
    const double s = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    const double th = atan2(s, c);
    if (c > -0.7) {
        const double f = s > 0.0 ? th / s : 1.0;
        for (int q = 0; q < 3; ++q)
            x[q] = f * w[q];
        return;
    }
    /* (Q + Q^T)/2 - c I = (1 - c) a a^T */
    double B[9];
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            B[3 * i + k] = 0.5 * (Q[3 * i + k] + Q[3 * k + i]) - (i == k ? c : 0.0);
    int k = 0;
    if (B[4] > B[3 * k + k])
        k = 1;
    if (B[8] > B[3 * k + k])
        k = 2;
    const double nrm = sqrt(B[3 * k + k] * (1.0 - c));
    double a[3] = {B[k] / nrm, B[3 + k] / nrm, B[6 + k] / nrm};
    if (a[0] * w[0] + a[1] * w[1] + a[2] * w[2] < 0.0)
        for (int q = 0; q < 3; ++q)
            a[q] = -a[q];
    for (int q = 0; q < 3; ++q)
        x[q] = th * a[q];
}

/* I + sign/2 hat(x) + d hat(x)^2: J_r^{-1}(x) (sign +1) or J_l^{-1}(x) (sign -1) */
static void so3_jinv(const double* x, double sign, double* Jm)
{
    const double t2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
    double d, dd;
    so3_jrinv_d(t2, &d, &dd);
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            Jm[3 * i + k] = (i == k ? 1.0 - d * t2 : 0.0) + d * x[i] * x[k];
    const double h = 0.5 * sign;
    Jm[1] -= h * x[2];
    Jm[2] += h * x[1];
    Jm[3] += h * x[2];
    Jm[5] -= h * x[0];
    Jm[6] -= h * x[1];
    Jm[7] += h * x[0];
}

/* R <- R (3 I - R^T R)/2 (sasaki.newton_schulz), in place */
static void so3_reorthonormalise(double* R)
{
    double M[9], Rn[9];
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            M[3 * i + k] = -0.5 * (R[i] * R[k] + R[3 + i] * R[3 + k] + R[6 + i] * R[6 + k]);
    M[0] += 1.5;
    M[4] += 1.5;
    M[8] += 1.5;
    so3_mul(R, M, Rn);
    memcpy(R, Rn, sizeof Rn);
}
