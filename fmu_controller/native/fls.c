/*
 * fls.c - the fuzzy logic system regressor, equations (7)-(9) of the paper; the C
 * counterpart of fmu_controller/fls.py, with the same operations in the same order.
 *
 * Rules sit on the lattice of one centre set per input, the last input varying fastest
 * (itertools.product order). With u_i = s_i x_i / sigma and centres c / sigma,
 *   xi_j = exp(-|u - c_j|^2)                (7)
 *   Phi_j = xi_j / sum_l xi_l               (8),   y = W^T Phi   (9).
 * xi_j is a product of one-dimensional Gaussians, and on a full lattice the normaliser is
 * the product of the one-dimensional sums, so Phi is the outer product of the per-input
 * factors g_i / sum g_i. Each factor is shifted by its nearest centre c* (found by
 * bisecting the midpoints of the sorted centres):
 *   -(u - c)^2 + (u - c*)^2 = (c - c*)(2u - c - c*) <= 0,
 * so the nearest centre gets exp(0) = 1, every sum is >= 1 and a far input gives a
 * one-hot Phi instead of 0/0. The product of the sums is applied once, to the last factor.
 */
#include <math.h>

#include "ctl_internal.h"

static void sort_ascending(double *v, size_t n)
{
    size_t i, j;
    for (i = 1; i < n; ++i) { /* insertion sort: a few centres per input */
        const double x = v[i];
        for (j = i; j > 0 && v[j - 1] > x; --j)
            v[j] = v[j - 1];
        v[j] = x;
    }
}

void ctl_basis_init(CtlBasis *basis, const CtlConfig *cfg, double width)
{
    size_t i, j, offset = 0;
    basis->n_inputs = cfg->n_inputs;
    basis->n_rules = cfg->n_rules;
    for (i = 0; i < cfg->n_inputs; ++i) {
        const size_t m = cfg->n_centres[i];
        double *scaled = basis->scaled + offset, *ordered = basis->ordered + offset;
        size_t distinct = 0;
        basis->signal[i] = cfg->signal[i];
        basis->gain[i] = cfg->scaling[i] / width;
        basis->count[i] = m;
        basis->offset[i] = offset;
        for (j = 0; j < m; ++j) {
            scaled[j] = cfg->centres[offset + j] / width;
            ordered[j] = scaled[j];
        }
        sort_ascending(ordered, m);
        for (j = 0; j < m; ++j) /* sorted(set(...)) */
            if (distinct == 0 || ordered[j] != ordered[distinct - 1])
                ordered[distinct++] = ordered[j];
        basis->n_ordered[i] = distinct;
        for (j = 0; j + 1 < distinct; ++j)
            basis->midpoints[offset + j] = (ordered[j] + ordered[j + 1]) / 2;
        offset += m;
    }
}

/* bisect.bisect_right: the number of midpoints <= u */
static size_t bisect_right(const double *v, size_t n, double u)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if (u < v[mid])
            hi = mid;
        else
            lo = mid + 1;
    }
    return lo;
}

void ctl_basis_evaluate(CtlBasis *basis, const double *signals, double *out)
{
    size_t i, j, p;
    double total = 1.0, inverse_total;
    const size_t last = basis->n_inputs - 1;
    for (i = 0; i < basis->n_inputs; ++i) {
        const size_t offset = basis->offset[i], m = basis->count[i];
        const double u = signals[basis->signal[i]] * basis->gain[i];
        const double nearest = basis->ordered[offset + bisect_right(
            basis->midpoints + offset, basis->n_ordered[i] - 1, u)];
        const double twice_u_minus_nearest = 2.0 * u - nearest;
        double factor_sum = 0.0;
        for (j = 0; j < m; ++j) {
            const double c = basis->scaled[offset + j];
            const double g = exp((c - nearest) * (twice_u_minus_nearest - c)); /* (7) */
            basis->factors[offset + j] = g;
            factor_sum += g;
        }
        total *= factor_sum;
    }
    inverse_total = 1.0 / total; /* (8): normalise once, through the last factor */
    for (j = 0; j < basis->count[last]; ++j)
        basis->factors[basis->offset[last] + j] *= inverse_total;
    /* The lattice product g_0 x g_1 x ..., expanded in place from the back: entry a of
     * the product so far becomes entries a m .. a m + m - 1 of the next one. */
    p = basis->count[0];
    for (j = 0; j < p; ++j)
        out[j] = basis->factors[j];
    for (i = 1; i < basis->n_inputs; ++i) {
        const size_t m = basis->count[i];
        const double *g = basis->factors + basis->offset[i];
        size_t a = p;
        if (m == 4) { /* the paper's four centres per input: four products side by side */
            const double g0 = g[0], g1 = g[1], g2 = g[2], g3 = g[3];
            while (a-- > 0) {
                const double left = out[a];
                out[4 * a + 3] = left * g3;
                out[4 * a + 2] = left * g2;
                out[4 * a + 1] = left * g1;
                out[4 * a] = left * g0;
            }
        } else {
            while (a-- > 0) {
                const double left = out[a];
                for (j = m; j-- > 0;)
                    out[a * m + j] = left * g[j];
            }
        }
        p *= m;
    }
}
