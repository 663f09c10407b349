/*
 * kernels_body.h - the loops over the matrices: the products with the lower triangle of
 * the symmetric B (adaptation.c) and the Householder reduction of lambda_min(H) (eigen.c);
 * and the elementwise loops of a step over the weights (core.c, adaptation.c).
 * Not a header of its own: kernels.c includes it twice, once as portable C and once
 * compiled for AVX2, with KERNEL(name) naming each copy, KERNEL_TARGET its target and
 * KERNEL_VECTORS 1 in the AVX2 copy. There the two products with B are written in GCC's
 * and Clang's vectors of four doubles (CtlVector), four rows of B a pass; the reduction
 * and the elementwise loops are the same C in both. Either way each copy does the same IEEE operations in the same order
 * (no fused multiply-add: the build has -ffp-contract=off and the target is "avx2", not
 * "fma"), so the results are the same bit for bit
 * (tests/native/test_controller_core_kernels.py).
 *
 * Every sum of products runs in four partial sums (the terms j = 0, 1, 2, 3 mod 4; lane q
 * of a CtlVector is partial sum q), added as (s0 + s1) + (s2 + s3) with the last n mod 4
 * terms in s0, and every elementwise loop goes in steps of four: compilers vectorise the
 * plain C at -O2 without changing a bit.
 */

/* The symmetric B is kept in its lower triangle (j <= i); the entries above the diagonal
 * are never read and hold nothing meaningful (ctl_state_save writes their mirror images).
 * Its products read each entry twice, as B[i][j] and as B[j][i]: half the memory of the
 * whole matrix. */

#if KERNEL_VECTORS
/* Four doubles all x. */
#define CTL_BROADCAST(x) {(x), (x), (x), (x)}
/* The sum of a row's partial sums, (s0 + s1) + (s2 + s3), with its tail already in s0. */
#define CTL_ROW_SUM(s0, v) (((s0) + (v)[1]) + ((v)[2] + (v)[3]))

/* The AVX2 copy: four rows i .. i + 3 (i a multiple of 4) in one pass over x and y, in
 * explicit vectors of four doubles (lane q holds the partial sum q of each row, as s0..s3
 * below). y[j] takes row i's term, then row i + 1's, i + 2's and i + 3's, as one row after
 * the other would; the four rows have the same whole fours below i, and their last terms
 * (the 4 x 4 block on the diagonal) are taken row after row as the portable copy takes
 * them: the same operations in the same order, only fewer loads and stores. The last
 * m mod 4 rows go one at a time. */
KERNEL_TARGET static void KERNEL(symmetric_times)(const double *restrict b, size_t ld,
                                                  size_t m, const double *restrict x,
                                                  double *restrict y)
{
    size_t i, j;
    for (i = 0; i < m; ++i)
        y[i] = 0.0;
    for (i = 0; i + 3 < m; i += 4) {
        const double *restrict r0 = b + i * ld, *restrict r1 = r0 + ld,
                               *restrict r2 = r1 + ld, *restrict r3 = r2 + ld;
        const double x0 = x[i], x1 = x[i + 1], x2 = x[i + 2], x3 = x[i + 3];
        const CtlVector v0 = CTL_BROADCAST(x0), v1 = CTL_BROADCAST(x1),
                        v2 = CTL_BROADCAST(x2), v3 = CTL_BROADCAST(x3);
        CtlVector s0 = CTL_BROADCAST(0.0), s1 = s0, s2 = s0, s3 = s0;
        double t1, t2, t3;
        for (j = 0; j < i; j += 4) {
            const CtlVector X = *(const CtlVector *)(x + j),
                            A0 = *(const CtlVector *)(r0 + j),
                            A1 = *(const CtlVector *)(r1 + j),
                            A2 = *(const CtlVector *)(r2 + j),
                            A3 = *(const CtlVector *)(r3 + j);
            s0 += A0 * X;
            s1 += A1 * X;
            s2 += A2 * X;
            s3 += A3 * X;
            *(CtlVector *)(y + j) =
                (((*(CtlVector *)(y + j) + A0 * v0) + A1 * v1) + A2 * v2) + A3 * v3;
        }
        /* the diagonal block, row after row: row r's terms j = i .. i + r - 1, then its
         * sum and diagonal term into y[i + r] */
        y[i] += CTL_ROW_SUM(s0[0], s0) + r0[i] * x0;
        t1 = s1[0] + r1[i] * x[i];
        y[i] += r1[i] * x1;
        y[i + 1] += CTL_ROW_SUM(t1, s1) + r1[i + 1] * x1;
        t2 = (s2[0] + r2[i] * x[i]) + r2[i + 1] * x[i + 1];
        y[i] += r2[i] * x2;
        y[i + 1] += r2[i + 1] * x2;
        y[i + 2] += CTL_ROW_SUM(t2, s2) + r2[i + 2] * x2;
        t3 = ((s3[0] + r3[i] * x[i]) + r3[i + 1] * x[i + 1]) + r3[i + 2] * x[i + 2];
        y[i] += r3[i] * x3;
        y[i + 1] += r3[i + 1] * x3;
        y[i + 2] += r3[i + 2] * x3;
        y[i + 3] += CTL_ROW_SUM(t3, s3) + r3[i + 3] * x3;
    }
    for (; i < m; ++i) { /* the last m mod 4 rows, one at a time */
        const double *restrict row = b + i * ld;
        const double xi = x[i];
        const CtlVector vi = CTL_BROADCAST(xi);
        CtlVector s = CTL_BROADCAST(0.0);
        double s0;
        for (j = 0; j + 3 < i; j += 4) {
            const CtlVector A = *(const CtlVector *)(row + j), X = *(const CtlVector *)(x + j);
            s += A * X;
            *(CtlVector *)(y + j) += A * vi;
        }
        s0 = s[0];
        for (; j < i; ++j) {
            s0 += row[j] * x[j];
            y[j] += row[j] * xi;
        }
        y[i] += CTL_ROW_SUM(s0, s) + row[i] * xi;
    }
}
#else
/* y[0..m-1] = S x for the symmetric m x m S of the lower triangle of b (row stride ld):
 * row by row, the row's sum of products (four partial sums) plus the diagonal, and the
 * row times x[i] scattered onto y[0..i-1]. */
KERNEL_TARGET static void KERNEL(symmetric_times)(const double *restrict b, size_t ld,
                                                  size_t m, const double *restrict x,
                                                  double *restrict y)
{
    size_t i, j;
    x = CTL_ALIGNED(x);
    y = CTL_ALIGNED(y);
    for (i = 0; i < m; ++i)
        y[i] = 0.0;
    for (i = 0; i < m; ++i) {
        const double *restrict row = CTL_ALIGNED(b + i * ld);
        const double xi = x[i];
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (j = 0; j + 3 < i; j += 4) {
            s0 += row[j] * x[j];
            s1 += row[j + 1] * x[j + 1];
            s2 += row[j + 2] * x[j + 2];
            s3 += row[j + 3] * x[j + 3];
            y[j] += row[j] * xi;
            y[j + 1] += row[j + 1] * xi;
            y[j + 2] += row[j + 2] * xi;
            y[j + 3] += row[j + 3] * xi;
        }
        for (; j < i; ++j) {
            s0 += row[j] * x[j];
            y[j] += row[j] * xi;
        }
        y[i] += ((s0 + s1) + (s2 + s3)) + row[i] * xi;
    }
}
#endif

#if KERNEL_VECTORS
/* Row r's entry j of b += z z^T: p = b[r][j] + z[r] z[j], stored; its term of row r's sum
 * into t and its term of y[j] (row r, x[r] = xr). */
#define CTL_UPDATE(row, zr, xr, j, t)             \
    do {                                          \
        const double p_ = (row)[j] + (zr) * z[j]; \
        (row)[j] = p_;                            \
        (t) += p_ * x[j];                         \
        y[j] += p_ * (xr);                        \
    } while (0)
/* Row r's diagonal entry updated, and y[r] += its sum (tail in t) + the diagonal term. */
#define CTL_DIAGONAL(row, r, zr, xr, t, s)                   \
    do {                                                     \
        const double d_ = (row)[r] + (zr) * (zr);            \
        (row)[r] = d_;                                       \
        y[r] += CTL_ROW_SUM(t, s) + d_ * (xr);               \
    } while (0)

/* The lower triangle of b += z z^T (m x m, stride ld), and in the same pass y = b x with
 * the new b: the AVX2 copy, four rows at a time as its symmetric_times. */
KERNEL_TARGET static void KERNEL(rank_one_times)(double *restrict b, size_t ld, size_t m,
                                                 const double *restrict z,
                                                 const double *restrict x,
                                                 double *restrict y)
{
    size_t i, j;
    for (i = 0; i < m; ++i)
        y[i] = 0.0;
    for (i = 0; i + 3 < m; i += 4) {
        double *restrict r0 = b + i * ld, *restrict r1 = r0 + ld, *restrict r2 = r1 + ld,
                         *restrict r3 = r2 + ld;
        const double x0 = x[i], x1 = x[i + 1], x2 = x[i + 2], x3 = x[i + 3];
        const double z0 = z[i], z1 = z[i + 1], z2 = z[i + 2], z3 = z[i + 3];
        const CtlVector v0 = CTL_BROADCAST(x0), v1 = CTL_BROADCAST(x1),
                        v2 = CTL_BROADCAST(x2), v3 = CTL_BROADCAST(x3);
        const CtlVector w0 = CTL_BROADCAST(z0), w1 = CTL_BROADCAST(z1),
                        w2 = CTL_BROADCAST(z2), w3 = CTL_BROADCAST(z3);
        CtlVector s0 = CTL_BROADCAST(0.0), s1 = s0, s2 = s0, s3 = s0;
        double t0, t1, t2, t3;
        for (j = 0; j < i; j += 4) {
            const CtlVector Z = *(const CtlVector *)(z + j), X = *(const CtlVector *)(x + j);
            const CtlVector A0 = *(CtlVector *)(r0 + j) + w0 * Z,
                            A1 = *(CtlVector *)(r1 + j) + w1 * Z,
                            A2 = *(CtlVector *)(r2 + j) + w2 * Z,
                            A3 = *(CtlVector *)(r3 + j) + w3 * Z;
            *(CtlVector *)(r0 + j) = A0;
            *(CtlVector *)(r1 + j) = A1;
            *(CtlVector *)(r2 + j) = A2;
            *(CtlVector *)(r3 + j) = A3;
            s0 += A0 * X;
            s1 += A1 * X;
            s2 += A2 * X;
            s3 += A3 * X;
            *(CtlVector *)(y + j) =
                (((*(CtlVector *)(y + j) + A0 * v0) + A1 * v1) + A2 * v2) + A3 * v3;
        }
        /* the diagonal block, row after row, as in symmetric_times */
        t0 = s0[0];
        CTL_DIAGONAL(r0, i, z0, x0, t0, s0);
        t1 = s1[0];
        CTL_UPDATE(r1, z1, x1, i, t1);
        CTL_DIAGONAL(r1, i + 1, z1, x1, t1, s1);
        t2 = s2[0];
        CTL_UPDATE(r2, z2, x2, i, t2);
        CTL_UPDATE(r2, z2, x2, i + 1, t2);
        CTL_DIAGONAL(r2, i + 2, z2, x2, t2, s2);
        t3 = s3[0];
        CTL_UPDATE(r3, z3, x3, i, t3);
        CTL_UPDATE(r3, z3, x3, i + 1, t3);
        CTL_UPDATE(r3, z3, x3, i + 2, t3);
        CTL_DIAGONAL(r3, i + 3, z3, x3, t3, s3);
    }
    for (; i < m; ++i) { /* the last m mod 4 rows, one at a time */
        double *restrict row = b + i * ld;
        const double zi = z[i], xi = x[i];
        const CtlVector vz = CTL_BROADCAST(zi), vi = CTL_BROADCAST(xi);
        CtlVector s = CTL_BROADCAST(0.0);
        double s0;
        for (j = 0; j + 3 < i; j += 4) {
            const CtlVector A = *(CtlVector *)(row + j) + vz * *(const CtlVector *)(z + j);
            *(CtlVector *)(row + j) = A;
            s += A * *(const CtlVector *)(x + j);
            *(CtlVector *)(y + j) += A * vi;
        }
        s0 = s[0];
        for (; j < i; ++j)
            CTL_UPDATE(row, zi, xi, j, s0);
        CTL_DIAGONAL(row, i, zi, xi, s0, s);
    }
}
#undef CTL_UPDATE
#undef CTL_DIAGONAL
#undef CTL_ROW_SUM
#undef CTL_BROADCAST
#else
/* The lower triangle of b += z z^T (m x m, stride ld), and in the same pass y = b x with
 * the new b, as symmetric_times. */
KERNEL_TARGET static void KERNEL(rank_one_times)(double *restrict b, size_t ld, size_t m,
                                                 const double *restrict z,
                                                 const double *restrict x,
                                                 double *restrict y)
{
    size_t i, j;
    z = CTL_ALIGNED(z);
    x = CTL_ALIGNED(x);
    y = CTL_ALIGNED(y);
    for (i = 0; i < m; ++i)
        y[i] = 0.0;
    for (i = 0; i < m; ++i) {
        double *restrict row = CTL_ALIGNED(b + i * ld);
        const double zi = z[i], xi = x[i];
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0, bii;
        for (j = 0; j + 3 < i; j += 4) {
            const double b0 = row[j] + zi * z[j], b1 = row[j + 1] + zi * z[j + 1],
                         b2 = row[j + 2] + zi * z[j + 2], b3 = row[j + 3] + zi * z[j + 3];
            row[j] = b0;
            row[j + 1] = b1;
            row[j + 2] = b2;
            row[j + 3] = b3;
            s0 += b0 * x[j];
            s1 += b1 * x[j + 1];
            s2 += b2 * x[j + 2];
            s3 += b3 * x[j + 3];
            y[j] += b0 * xi;
            y[j + 1] += b1 * xi;
            y[j + 2] += b2 * xi;
            y[j + 3] += b3 * xi;
        }
        for (; j < i; ++j) {
            const double bij = row[j] + zi * z[j];
            row[j] = bij;
            s0 += bij * x[j];
            y[j] += bij * xi;
        }
        bii = row[i] + zi * zi;
        row[i] = bii;
        y[i] += ((s0 + s1) + (s2 + s3)) + bii * xi;
    }
}
#endif

/* row[0..m-1] -= uj q + qj u, in fours (vectorisable) */
KERNEL_TARGET static void KERNEL(update_row)(double *restrict row, double uj, double qj,
                                             const double *restrict q,
                                             const double *restrict u, size_t m)
{
    size_t k;
    row = CTL_ALIGNED(row);
    q = CTL_ALIGNED(q);
    u = CTL_ALIGNED(u);
    for (k = 0; k + 3 < m; k += 4) {
        row[k] -= uj * q[k] + qj * u[k];
        row[k + 1] -= uj * q[k + 1] + qj * u[k + 1];
        row[k + 2] -= uj * q[k + 2] + qj * u[k + 2];
        row[k + 3] -= uj * q[k + 3] + qj * u[k + 3];
    }
    for (; k < m; ++k)
        row[k] -= uj * q[k] + qj * u[k];
}

/* update_row for rows j and j + 1 of a (stride ld) in one pass over q and u: entries
 * 0 .. j of both, then row j + 1's entry j + 1; each entry as update_row computes it. */
KERNEL_TARGET static void KERNEL(update_two_rows)(double *restrict row, size_t ld, double uj,
                                                  double qj, double uk, double qk,
                                                  const double *restrict q,
                                                  const double *restrict u, size_t j)
{
    double *restrict next = row + ld;
    const size_t m = j + 1;
    size_t k;
    row = CTL_ALIGNED(row);
    next = CTL_ALIGNED(next);
    q = CTL_ALIGNED(q);
    u = CTL_ALIGNED(u);
    for (k = 0; k + 3 < m; k += 4) {
        row[k] -= uj * q[k] + qj * u[k];
        row[k + 1] -= uj * q[k + 1] + qj * u[k + 1];
        row[k + 2] -= uj * q[k + 2] + qj * u[k + 2];
        row[k + 3] -= uj * q[k + 3] + qj * u[k + 3];
        next[k] -= uk * q[k] + qk * u[k];
        next[k + 1] -= uk * q[k + 1] + qk * u[k + 1];
        next[k + 2] -= uk * q[k + 2] + qk * u[k + 2];
        next[k + 3] -= uk * q[k + 3] + qk * u[k + 3];
    }
    for (; k < m; ++k) {
        row[k] -= uj * q[k] + qj * u[k];
        next[k] -= uk * q[k] + qk * u[k];
    }
    next[m] -= uk * q[m] + qk * u[m];
}

/* Householder tridiagonalisation of the lower triangle of a (n x n, row-major with the
 * stride ld, a multiple of 4, aligned, destroyed): diagonal d[0..n-1], sub-diagonal e[1..n-1]
 * (e[0] = 0); p (aligned) has n doubles of room. The eigenvalue-only form of the classic
 * tred2 algorithm: row i is reduced by the reflection I - u u^T / h, and the block before
 * it by A <- A - u q^T - q u^T, q = p - (u.p / 2h) u, p = A u / h. */
KERNEL_TARGET static void KERNEL(tridiagonalise)(double *a, size_t n, size_t ld, double *d,
                                                 double *e, double *p)
{
    size_t i, j, k;
    for (i = n - 1; i > 0; --i) {
        const size_t l = i - 1;
        double *ai = a + i * ld;
        double h = 0.0, scale = 0.0;
        for (k = 0; k <= l; ++k)
            scale += fabs(ai[k]);
        if (l == 0 || scale == 0.0) {
            e[i] = ai[l];
        } else {
            double f, g, hh, inv_h;
            for (k = 0; k <= l; ++k) { /* (1 / scale overflows for a subnormal scale) */
                ai[k] /= scale;
                h += ai[k] * ai[k];
            }
            f = ai[l];
            g = f >= 0.0 ? -sqrt(h) : sqrt(h);
            e[i] = scale * g;
            h -= f * g;
            ai[l] = f - g; /* u = ai[0..l] */
            KERNEL(symmetric_times)(a, ld, l + 1, ai, p); /* p = A u */
            f = 0.0;
            inv_h = 1.0 / h; /* h >= 1 / (l + 1)^2: the row is scaled to |row|_1 = 1 */
            for (j = 0; j <= l; ++j) {
                p[j] *= inv_h;
                f += p[j] * ai[j];
            }
            hh = f / (h + h);
            for (j = 0; j <= l; ++j)
                p[j] -= hh * ai[j]; /* q */
            for (j = 0; j + 1 <= l; j += 2) /* the rows j <= l are not row i */
                KERNEL(update_two_rows)(a + j * ld, ld, ai[j], p[j], ai[j + 1], p[j + 1], p,
                                        ai, j);
            if (j == l)
                KERNEL(update_row)(a + j * ld, ai[j], p[j], p, ai, j + 1);
        }
    }
    e[0] = 0.0;
    for (i = 0; i < n; ++i)
        d[i] = a[i * ld + i];
}

/* The elementwise loops of a step over the n weights (core.c, adaptation.c), in fours so
 * that the AVX2 copy runs them in vectors of four: the same expressions as the plain loops
 * they replace, element by element, so the same results. */

/* y[i] = (a x[i] + b u[i]) + c v[i] */
KERNEL_TARGET static void KERNEL(combine3)(double *restrict y, double a,
                                           const double *restrict x, double b,
                                           const double *restrict u, double c,
                                           const double *restrict v, size_t n)
{
    size_t i;
    for (i = 0; i + 3 < n; i += 4) {
        y[i] = a * x[i] + b * u[i] + c * v[i];
        y[i + 1] = a * x[i + 1] + b * u[i + 1] + c * v[i + 1];
        y[i + 2] = a * x[i + 2] + b * u[i + 2] + c * v[i + 2];
        y[i + 3] = a * x[i + 3] + b * u[i + 3] + c * v[i + 3];
    }
    for (; i < n; ++i)
        y[i] = a * x[i] + b * u[i] + c * v[i];
}

/* y[i] = a x[i] + b u[i] */
KERNEL_TARGET static void KERNEL(combine2)(double *restrict y, double a,
                                           const double *restrict x, double b,
                                           const double *restrict u, size_t n)
{
    size_t i;
    for (i = 0; i + 3 < n; i += 4) {
        y[i] = a * x[i] + b * u[i];
        y[i + 1] = a * x[i + 1] + b * u[i + 1];
        y[i + 2] = a * x[i + 2] + b * u[i + 2];
        y[i + 3] = a * x[i + 3] + b * u[i + 3];
    }
    for (; i < n; ++i)
        y[i] = a * x[i] + b * u[i];
}

/* The Adams-Bashforth step: row[i] = increment[i], increment[i] = a row[i] + b other[i],
 * W[i] += increment[i] (with a = 3/2, b = -1/2); W[i] += increment[i] alone if row is
 * NULL. */
KERNEL_TARGET static void KERNEL(add_increment)(double *restrict W, double *restrict increment,
                                                double *restrict row, double a,
                                                const double *restrict other, double b,
                                                size_t n)
{
    size_t i = 0;
    if (row != NULL) {
        for (; i + 3 < n; i += 4) {
            const double g0 = increment[i], g1 = increment[i + 1], g2 = increment[i + 2],
                         g3 = increment[i + 3];
            const double d0 = a * g0 + b * other[i], d1 = a * g1 + b * other[i + 1],
                         d2 = a * g2 + b * other[i + 2], d3 = a * g3 + b * other[i + 3];
            row[i] = g0;
            row[i + 1] = g1;
            row[i + 2] = g2;
            row[i + 3] = g3;
            increment[i] = d0;
            increment[i + 1] = d1;
            increment[i + 2] = d2;
            increment[i + 3] = d3;
            W[i] += d0;
            W[i + 1] += d1;
            W[i + 2] += d2;
            W[i + 3] += d3;
        }
        for (; i < n; ++i) {
            row[i] = increment[i];
            increment[i] = a * row[i] + b * other[i];
            W[i] += increment[i];
        }
        return;
    }
    for (; i + 3 < n; i += 4) {
        W[i] += increment[i];
        W[i + 1] += increment[i + 1];
        W[i + 2] += increment[i + 2];
        W[i + 3] += increment[i + 3];
    }
    for (; i < n; ++i)
        W[i] += increment[i];
}

/* The sum of x[i] y[i] in four partial sums, as ctl_dot */
KERNEL_TARGET static double KERNEL(dot)(const double *restrict x, const double *restrict y,
                                        size_t n)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    size_t j;
    for (j = 0; j + 3 < n; j += 4) {
        s0 += x[j] * y[j];
        s1 += x[j + 1] * y[j + 1];
        s2 += x[j + 2] * y[j + 2];
        s3 += x[j + 3] * y[j + 3];
    }
    for (; j < n; ++j)
        s0 += x[j] * y[j];
    return (s0 + s1) + (s2 + s3);
}
