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

/* Householder tridiagonalisation of the lower triangle of a (n x n, row-major, destroyed):
 * diagonal d[0..n-1], sub-diagonal e[1..n-1] (e[0] = 0). The eigenvalue-only form of the
 * classic tred2 algorithm. */
static void tridiagonalise(double *a, size_t n, double *d, double *e)
{
    size_t i, j, k;
    for (i = n - 1; i > 0; --i) {
        const size_t l = i - 1;
        double *ai = a + i * n;
        double h = 0.0;
        if (l > 0) {
            double scale = 0.0;
            for (k = 0; k <= l; ++k)
                scale += fabs(ai[k]);
            if (scale == 0.0) {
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
                ai[l] = f - g;
                f = 0.0;
                for (j = 0; j <= l; ++j) { /* p = A u / h, into e[0..l] */
                    const double *aj = a + j * n;
                    g = 0.0;
                    for (k = 0; k <= j; ++k)
                        g += aj[k] * ai[k];
                    for (k = j + 1; k <= l; ++k)
                        g += a[k * n + j] * ai[k];
                    e[j] = g / h;
                    f += e[j] * ai[j];
                }
                hh = f / (h + h);
                for (j = 0; j <= l; ++j) { /* A -= u q^T + q u^T, q = p - hh u */
                    double *aj = a + j * n;
                    f = ai[j];
                    e[j] = g = e[j] - hh * f;
                    for (k = 0; k <= j; ++k)
                        aj[k] -= f * e[k] + g * ai[k];
                }
            }
        } else {
            e[i] = ai[l];
        }
        d[i] = h;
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
    double *copy = work, *d = work + n * n, *e = d + n;
    double lo = HUGE_VAL, hi = -HUGE_VAL, tolerance;
    size_t i, step;
    if (n == 0)
        return 0.0;
    for (i = 0; i < n; ++i)
        memcpy(copy + i * n, a + i * lda, n * sizeof(double));
    tridiagonalise(copy, n, d, e);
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
