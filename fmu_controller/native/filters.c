/*
 * filters.c - exact discretisations of the first-order filters (26) and of the forgetting
 * of H, G (28), and the split of the compensator delay (14) into whole steps and a
 * fraction. The C counterpart of fmu_controller/filters.py and of
 * fmu_common/delay_line.py split_delay; the same operations in the same order.
 *
 * (26) kappa dx_f/dt + x_f = u, advanced over [t_k-1, t_k] by
 *      x_f,k = a x_f,k-1 + b0 u_k + b1 u_k-1,  a = exp(-h/kappa),
 *      "foh" (u linear between samples): b0 = 1 - (kappa/h)(1 - a), b1 = (kappa/h)(1 - a) - a
 *      "zoh" (u held at u_k-1):          b0 = 0,                      b1 = 1 - a.
 * (28) dX/dt = -ell X + u for u held: X_k = exp(-ell h) X_k-1 + (1 - exp(-ell h))/ell u.
 */
#include <math.h>

#include "ctl_internal.h"

/** Relative and absolute tolerance for a whole number of steps (delay_line.WHOLE_STEP_RTOL). */
static const double WHOLE_STEP_RTOL = 1e-9;

void ctl_lowpass(double kappa, double h, int zoh, double *a, double *b0, double *b1)
{
    const double ratio = h / kappa;
    const double one_minus_a = -expm1(-ratio); /* 1 - exp(-h/kappa) without cancellation */
    *a = 1.0 - one_minus_a;
    if (zoh) {
        *b0 = 0.0;
        *b1 = one_minus_a;
    } else {
        const double ramp = one_minus_a / ratio; /* (kappa / h) (1 - a) */
        *b0 = 1.0 - ramp;
        *b1 = ramp - *a;
    }
}

void ctl_forgetting(double ell, double h, double *decay, double *weight)
{
    const double one_minus_decay = -expm1(-ell * h);
    *decay = 1.0 - one_minus_decay;
    *weight = one_minus_decay / ell;
}

double ctl_round_half_even(double x)
{
    double r = floor(x);
    const double diff = x - r;
    if (diff > 0.5 || (diff == 0.5 && fmod(r, 2.0) != 0.0))
        r += 1.0;
    return r;
}

/* math.isclose(a, b, rel_tol, abs_tol) */
static int is_close(double a, double b, double rel_tol, double abs_tol)
{
    const double diff = fabs(a - b);
    const double larger = fabs(a) > fabs(b) ? fabs(a) : fabs(b);
    const double bound = rel_tol * larger > abs_tol ? rel_tol * larger : abs_tol;
    return a == b || diff <= bound;
}

int ctl_split_delay(double delay, double h, size_t *whole, double *fraction)
{
    const double ratio = delay / h;
    const double nearest = ctl_round_half_even(ratio);
    /* (double)SIZE_MAX rounds up; half of it leaves room for the two extra samples */
    if (!(ratio < (double)((size_t)-1) / 2.0))
        return -1;
    if (is_close(ratio, nearest, WHOLE_STEP_RTOL, WHOLE_STEP_RTOL)) {
        *whole = (size_t)nearest;
        *fraction = 0.0;
    } else {
        const double floor_ratio = floor(ratio);
        *whole = (size_t)floor_ratio;
        *fraction = ratio - floor_ratio;
    }
    return 0;
}
