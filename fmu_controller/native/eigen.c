/*
 * eigen.c - the smallest eigenvalue of a symmetric matrix, for the PE monitor
 * lambda_min(H) of Remark 5 (Python: numpy.linalg.eigvalsh(B_H)[0]). No LAPACK.
 *
 * Method: Householder reduction to tridiagonal form T = Q^T A Q (n - 2 reflections,
 * 4/3 n^3 flops, about 0.1 ms for n = 64), then bisection on the Sturm sequence of T:
 * the number of negative pivots of the LDL^T factorisation of T - x I is the number of
 * eigenvalues below x. Both steps are backward stable, so the result is within a small
 * multiple of n eps |A| of the true eigenvalue, as LAPACK's is; the two agree to that
 * absolute accuracy, not relatively (lambda_min(H) is round-off near 0 when Phi is not
 * persistently exciting). Cyclic Jacobi would cost about ten times more at n = 64.
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "ctl_internal.h"

/** Bisection steps at most (about 53 are needed to reach the tolerance). */
#define BISECTION_STEPS 200

/* p[0..l] = A u for the symmetric leading block of a (lower triangle, row-major, stride n):
 * one pass over the rows, each element used twice (as A[r][k] and as A[k][r]). */
static void symmetric_times(const double *a, size_t n, size_t l, const double *restrict u,
                            double *restrict p)
{
    size_t r, k;
    for (k = 0; k <= l; ++k)
        p[k] = 0.0;
    for (r = 0; r <= l; ++r) {
        const double *restrict row = a + r * n;
        const double ur = u[r];
        double s0 = 0.0, s1 = 0.0;
        for (k = 0; k + 1 < r; k += 2) {
            s0 += row[k] * u[k];
            s1 += row[k + 1] * u[k + 1];
            p[k] += row[k] * ur;
            p[k + 1] += row[k + 1] * ur;
        }
        for (; k < r; ++k) {
            s0 += row[k] * u[k];
            p[k] += row[k] * ur;
        }
        p[r] += (s0 + s1) + row[r] * ur;
    }
}

/* Householder tridiagonalisation of the lower triangle of a (n x n, row-major, destroyed):
 * diagonal d[0..n-1], sub-diagonal e[1..n-1] (e[0] = 0); p has n doubles of room. The
 * eigenvalue-only form of the classic tred2 algorithm: row i is reduced by the reflection
 * I - u u^T / h, and the block before it by A <- A - u q^T - q u^T, q = p - (u.p / 2h) u,
 * p = A u / h. */
static void tridiagonalise(double *a, size_t n, double *d, double *e, double *p)
{
    size_t i, j, k;
    for (i = n - 1; i > 0; --i) {
        const size_t l = i - 1;
        double *ai = a + i * n;
        double h = 0.0, scale = 0.0;
        for (k = 0; k <= l; ++k)
            scale += fabs(ai[k]);
        if (l == 0 || scale == 0.0) {
            e[i] = ai[l];
        } else {
            double f, g, hh;
            for (k = 0; k <= l; ++k) {
                ai[k] /= scale;
                h += ai[k] * ai[k];
            }
            f = ai[l];
            g = f >= 0.0 ? -sqrt(h) : sqrt(h);
            e[i] = scale * g;
            h -= f * g;
            ai[l] = f - g; /* u = ai[0..l] */
            symmetric_times(a, n, l, ai, p);
            f = 0.0;
            for (j = 0; j <= l; ++j) {
                p[j] /= h;
                f += p[j] * ai[j];
            }
            hh = f / (h + h);
            for (j = 0; j <= l; ++j)
                p[j] -= hh * ai[j]; /* q */
            for (j = 0; j <= l; ++j) {
                double *restrict aj = a + j * n;
                const double uj = ai[j], qj = p[j];
                for (k = 0; k + 1 <= j; k += 2) {
                    aj[k] -= uj * p[k] + qj * ai[k];
                    aj[k + 1] -= uj * p[k + 1] + qj * ai[k + 1];
                }
                for (; k <= j; ++k)
                    aj[k] -= uj * p[k] + qj * ai[k];
            }
        }
    }
    e[0] = 0.0;
    for (i = 0; i < n; ++i)
        d[i] = a[i * n + i];
}

/* Number of eigenvalues of the tridiagonal (d, e) below x. */
static size_t count_below(const double *d, const double *e, size_t n, double x)
{
    size_t i, count = 0;
    double q = d[0] - x;
    if (q < 0.0)
        ++count;
    for (i = 1; i < n; ++i) {
        if (q == 0.0)
            q = DBL_EPSILON * (fabs(e[i]) + DBL_MIN);
        q = d[i] - x - e[i] * e[i] / q;
        if (q < 0.0)
            ++count;
    }
    return count;
}

double ctl_symmetric_lambda_min(const double *a, size_t n, size_t lda, double *work)
{
    double *copy = work, *d = work + n * n, *e = d + n, *p = e + n;
    double lo = HUGE_VAL, hi = -HUGE_VAL, tolerance;
    size_t i, step;
    if (n == 0)
        return 0.0;
    for (i = 0; i < n; ++i) /* the lower triangle */
        memcpy(copy + i * n, a + i * lda, (i + 1) * sizeof(double));
    tridiagonalise(copy, n, d, e, p);
    for (i = 0; i < n; ++i) { /* Gershgorin bounds of the spectrum */
        const double radius = fabs(e[i]) + (i + 1 < n ? fabs(e[i + 1]) : 0.0);
        if (!isfinite(d[i]) || !isfinite(radius))
            return NAN; /* numpy would refuse the matrix; the step reports divergence */
        if (d[i] - radius < lo)
            lo = d[i] - radius;
        if (d[i] + radius > hi)
            hi = d[i] + radius;
    }
    /* The tridiagonal reduction is accurate to about eps |A| absolutely: bisect to that. */
    tolerance = 0.5 * DBL_EPSILON * (fabs(lo) > fabs(hi) ? fabs(lo) : fabs(hi));
    for (step = 0; step < BISECTION_STEPS && hi - lo > tolerance; ++step) {
        const double mid = 0.5 * lo + 0.5 * hi;
        if (!(mid > lo && mid < hi))
            break; /* lo and hi are adjacent doubles */
        if (count_below(d, e, n, mid) >= 1)
            hi = mid;
        else
            lo = mid;
    }
    return 0.5 * lo + 0.5 * hi;
}
