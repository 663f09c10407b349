/*
 * adaptation.c - the auxiliary matrices and adaptive laws, equations (28)-(32) of the
 * paper; the C counterpart of fmu_controller/adaptation.py.
 *
 * (28) dH/dt = -ell H + Phi_f Phi_f^T,  dG/dt = -ell G + Phi_f V,  O = H W_hat - G.
 * Laws, each followed by the projection onto |W_hat| <= W_max (except "frozen"):
 *   "ft"       (31)-(32): dW_hat/dt = Gamma (Phi r - M), M = L O + L H O / max(|O|, eps_O)
 *   "emod":     Gamma (Phi r - nu |r| W_hat)
 *   "sigma":    Gamma (Phi r - sigma_m W_hat)
 *   "gradient": Gamma Phi r
 *   "frozen":   dW_hat/dt = 0.
 * Discretisation: "ab2", W_hat_k+1 = P(W_hat_k + h Gamma (3/2 g_k - 1/2 g_k-1)) (an Euler
 * step first), H and G by the midpoint rule (the means of Phi_f, V at both ends of the
 * step); "euler", W_hat_k+1 = P(W_hat_k + h Gamma g_k), H, G for Phi_f, V held.
 * P(w) = w min(1, W_max / |w|).
 *
 * Representation: [[H, G], [G^T, q]] = scale B. Each step multiplies scale by
 * exp(-ell h) and adds z z^T to B, z = sqrt(weight / scale) [Phi_f; V]; B is folded
 * (B <- scale B, scale <- 1) when scale falls below 1e-20. So O = scale O_B with
 * O_B = [B_H, B_G] [W_hat; -1], |O| = scale |O_B| and H O = scale^2 B_H O_B. Only the lower
 * triangle of the symmetric B is kept (kernels_body.h).
 */
#include <math.h>
#include <string.h>

#include "ctl_internal.h"

/** The scale s of H = s B is folded into B below this (adaptation.RENORMALISE_BELOW). */
static const double RENORMALISE_BELOW = 1e-20;
/** Weights of the newest and the previous bracket of the Adams-Bashforth method. */
static const double AB2_NEW = 1.5, AB2_OLD = -0.5;

size_t ctl_estimator_doubles(size_t n)
{
    /* B, z, W, O_B; HO_B, two increments, increment; work; each at an even offset */
    return (n + 1) * CTL_PADDED(n + 1) + 3 * CTL_PADDED(n + 1) + 4 * CTL_PADDED(n)
           + (n + 3) * CTL_PADDED(n);
}

void ctl_estimator_bind(CtlEstimator *est, size_t n, double *mem)
{
    const size_t ld = CTL_PADDED(n + 1), even = CTL_PADDED(n);
    est->n = n;
    est->ld = ld;
    est->B = mem;
    mem += (n + 1) * ld;
    est->z = mem;
    mem += ld;
    est->W = mem;
    mem += ld;
    est->O_B = mem;
    mem += ld;
    est->HO_B = mem;
    mem += even;
    est->inc[0] = mem;
    mem += even;
    est->inc[1] = mem;
    mem += even;
    est->increment = mem;
    mem += even;
    est->work = mem;
}

/* Every sum of products runs in four partial sums (the terms j = 0, 1, 2, 3 mod 4), added
 * as (s0 + s1) + (s2 + s3) with the last n mod 4 terms in s0, as the matrix loops of
 * kernels_body.h: compilers vectorise it at -O2 without changing a bit. */
double ctl_dot(const double *restrict x, const double *restrict y, size_t n)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    size_t j;
    x = CTL_ALIGNED(x);
    y = CTL_ALIGNED(y);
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

void ctl_estimator_reset(CtlEstimator *est, double W_initial)
{
    const size_t n = est->n;
    size_t i;
    memset(est->B, 0, (n + 1) * est->ld * sizeof(double));
    memset(est->z, 0, (n + 1) * sizeof(double));
    memset(est->O_B, 0, (n + 1) * sizeof(double));
    memset(est->HO_B, 0, n * sizeof(double));
    memset(est->inc[0], 0, n * sizeof(double));
    memset(est->inc[1], 0, n * sizeof(double));
    memset(est->increment, 0, n * sizeof(double));
    for (i = 0; i < n; ++i)
        est->W[i] = W_initial;
    est->W[n] = -1.0;
    est->scale = est->O_scale = 1.0;
    est->O_norm = est->lambda_min_H = 0.0;
    est->W_norm = sqrt(ctl_dot(est->W, est->W, n));
    est->updates = 0;
    est->O_B_ready = 0;
}

/* scale <- scale exp(-ell h), folded into B below RENORMALISE_BELOW */
static void decay_scale(CtlEstimator *est)
{
    double scale = est->scale * est->decay;
    if (scale < RENORMALISE_BELOW) {
        const size_t m = (est->n + 1) * est->ld; /* the padding stays 0 */
        size_t i;
        for (i = 0; i < m; ++i)
            est->B[i] *= scale;
        scale = 1.0;
    }
    est->scale = scale;
}

/* B += z z^T (its lower triangle), and in the same pass O_B = [B_H, B_G] [W_hat; -1] (28)
 * with the new B: W_hat does not change before the update that needs O. The last entry of
 * the product, [G^T, q] [W_hat; -1], is not part of O_B: O_B[n] stays 0. */
static void add_rank_one_and_O_B(CtlEstimator *est)
{
    ctl_rank_one_times(est->avx2, est->B, est->ld, est->n + 1, est->z, est->W, est->O_B);
    est->O_B[est->n] = 0.0;
    est->O_B_ready = 1;
}

void ctl_estimator_accumulate(CtlEstimator *est, const double *Phi_f, double V)
{
    const size_t n = est->n;
    double root;
    size_t i;
    decay_scale(est); /* (28): H, G, q decay, exactly for held Phi_f, V */
    root = sqrt(est->weight / est->scale);
    for (i = 0; i < n; ++i)
        est->z[i] = Phi_f[i] * root;
    est->z[n] = root * V;
    add_rank_one_and_O_B(est);
}

void ctl_estimator_accumulate_midpoint(CtlEstimator *est, const double *Phi_f_before,
                                       const double *Phi_f, double V, double V_before)
{
    const size_t n = est->n;
    double half;
    decay_scale(est); /* (28) by the midpoint rule */
    half = 0.5 * sqrt(est->weight / est->scale);
    ctl_combine2(est->avx2, est->z, half, Phi_f_before, half, Phi_f, n);
    est->z[n] = half * (V + V_before);
    add_rank_one_and_O_B(est);
}

/* O_B = [B_H, B_G] [W_hat; -1], O = scale O_B (28), |O| */
static void compute_O_B(CtlEstimator *est)
{
    const size_t n = est->n, m = n + 1;
    if (!est->O_B_ready) { /* else computed with the rank-one update of this step */
        ctl_symmetric_times(est->avx2, est->B, est->ld, m, est->W, est->O_B);
        est->O_B[n] = 0.0;
    }
    est->O_B_ready = 0;
    est->O_scale = est->scale;
    est->O_norm = est->scale * sqrt(ctl_dot_kernel(est->avx2, est->O_B, est->O_B, n));
}

void ctl_estimator_update(CtlEstimator *est, const double *Phi, double r)
{
    const size_t n = est->n;
    const double h_Gamma = est->h_Gamma;
    const double c_Phi = h_Gamma * r; /* the gradient term Gamma Phi r of every law */
    double c_O = 0.0, c_HO = 0.0, c_W = 0.0;
    double *increment = est->increment, *W = est->W;
    size_t i;
    compute_O_B(est);
    if (est->law == CTL_LAW_FROZEN)
        return;
    if (est->law == CTL_LAW_FT) { /* (31)-(32): -Gamma M = -Gamma L (O + H O / |O|) */
        const double scale = est->scale;
        const double guard = est->O_norm > est->O_epsilon ? est->O_norm : est->O_epsilon;
        ctl_symmetric_times(est->avx2, est->B, est->ld, n, est->O_B, est->HO_B); /* B_H O_B */
        c_O = -h_Gamma * est->L * scale;
        c_HO = -h_Gamma * est->L * scale * scale / guard;
        ctl_combine3(est->avx2, increment, c_Phi, Phi, c_O, est->O_B, c_HO, est->HO_B, n);
    } else {
        if (est->law == CTL_LAW_EMOD)
            c_W = -h_Gamma * est->nu * fabs(r);
        else if (est->law == CTL_LAW_SIGMA)
            c_W = -h_Gamma * est->sigma_m;
        for (i = 0; i < n; ++i)
            increment[i] = c_Phi * Phi[i] + c_W * W[i];
    }
    if (est->ab2) { /* h Gamma g_k into this turn's row, then 3/2 of it - 1/2 of the other */
        double *row = est->inc[est->updates & 1u];
        const double *other = est->inc[(est->updates & 1u) ^ 1u];
        if (est->updates) {
            ctl_add_increment(est->avx2, W, increment, row, AB2_NEW, other, AB2_OLD, n);
        } else { /* the first step: Euler */
            memcpy(row, increment, n * sizeof(double));
            ctl_add_increment(est->avx2, W, increment, NULL, 0.0, NULL, 0.0, n);
        }
        est->updates += 1;
    } else {
        ctl_add_increment(est->avx2, W, increment, NULL, 0.0, NULL, 0.0, n);
    }
    {
        const double squared_norm = ctl_dot_kernel(est->avx2, W, W, n);
        if (est->W_max < HUGE_VAL && squared_norm > est->W_max * est->W_max) {
            const double factor = est->W_max / sqrt(squared_norm); /* projection P */
            for (i = 0; i < n; ++i)
                W[i] *= factor;
            est->W_norm = sqrt(ctl_dot(W, W, n));
        } else {
            est->W_norm = sqrt(squared_norm);
        }
    }
}

void ctl_estimator_refresh_lambda_min(CtlEstimator *est)
{
    /* PE monitor of Remark 5: lambda_min(H) = scale lambda_min(B_H) */
    est->lambda_min_H = est->scale * ctl_symmetric_lambda_min(est->B, est->n, est->ld,
                                                              est->work, est->avx2);
}
