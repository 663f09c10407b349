/*
 * core.c - the sampled-data adaptive finite-time fuzzy suspension controller, equations
 * (12)-(32); the C counterpart of fmu_controller/core.py and of the per-step work of the
 * slave (suspension_controller_slave.py): finite checks, the fixed step, the compensator
 * delay tau_nominal + coupling_delay_steps h, U_max, divergence, held outputs.
 *
 * With the measurements x1, x2, x2dot at t_k (Remark 2):
 *   e1 = x1 (12),  S = K e1 + x2 (13),  Sdot = K x2 + x2dot,
 *   e_u = (U - U(t - tau)) / m_s (14),  r = Sdot + Lambda S + e_u (15),
 *   Ntilde = K x2dot + Lambda Sdot + S + r (19),
 *   Udot = -m_s (W_hat^T Phi + (k_s + 1) r) (24),  U = int Udot (23),
 *   filters (26) of r, Ntilde, S, Phi (and of the held Udot), and the regression target
 *   V = (r - r_f)/kappa - Ntilde_f - Udot_f/m_s + S_f + r_f (28).
 * One step from t_k to t_k+1, in this order: (12)-(15), (19), Phi (7)-(9); the filters
 * (26) from t_k-1 to t_k (skipped at k = 0); V (28), then H, G to t_k (midpoint rule for
 * "ab2", Phi_f and V held for "euler"; skipped at k = 0); Udot (24) with W_hat_k, then
 * O and W_hat_k+1 (31); lambda_min(H) every pe_check_steps steps; U_k+1 by two-step
 * Adams-Bashforth ("ab2", Euler at k = 0) or Euler, clipped to +-U_max with conditional
 * integration (no wind-up while saturated). U is linear over each step, so the delayed
 * U(t_k - tau) is the linear interpolation of the stored samples (delay.py).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl_internal.h"

/** A step within this relative tolerance of the fixed one is accepted (core.py). */
static const double STEP_SIZE_RELATIVE_TOLERANCE = 1e-9;
/** Adams-Bashforth weights of (23). */
static const double AB2_NEW = 1.5, AB2_OLD = -0.5;

static const char *const OUTPUT_NAMES[CTL_N_DIAGNOSTICS] = {
    "actuator_force", "actuator_force_rate", "S", "r", "e_u", "regression_target", "W_norm",
    "O_norm", "lambda_min_H"};

const char *ctl_output_name(size_t i)
{
    static const char *const WEIGHTS[CTL_N_WEIGHT_OUTPUTS] = {
"W_hat[1]", "W_hat[2]", "W_hat[3]", "W_hat[4]", "W_hat[5]", "W_hat[6]", "W_hat[7]",
        "W_hat[8]", "W_hat[9]", "W_hat[10]", "W_hat[11]", "W_hat[12]", "W_hat[13]",
        "W_hat[14]", "W_hat[15]", "W_hat[16]", "W_hat[17]", "W_hat[18]", "W_hat[19]",
        "W_hat[20]", "W_hat[21]", "W_hat[22]", "W_hat[23]", "W_hat[24]", "W_hat[25]",
        "W_hat[26]", "W_hat[27]", "W_hat[28]", "W_hat[29]", "W_hat[30]", "W_hat[31]",
        "W_hat[32]", "W_hat[33]", "W_hat[34]", "W_hat[35]", "W_hat[36]", "W_hat[37]",
        "W_hat[38]", "W_hat[39]", "W_hat[40]", "W_hat[41]", "W_hat[42]", "W_hat[43]",
        "W_hat[44]", "W_hat[45]", "W_hat[46]", "W_hat[47]", "W_hat[48]", "W_hat[49]",
        "W_hat[50]", "W_hat[51]", "W_hat[52]", "W_hat[53]", "W_hat[54]", "W_hat[55]",
        "W_hat[56]", "W_hat[57]", "W_hat[58]", "W_hat[59]", "W_hat[60]", "W_hat[61]",
        "W_hat[62]", "W_hat[63]", "W_hat[64]"};
    if (i < CTL_N_DIAGNOSTICS)
        return OUTPUT_NAMES[i];
    if (i < CTL_N_OUTPUTS)
        return WEIGHTS[i - CTL_N_DIAGNOSTICS];
    return NULL;
}

static void *default_alloc(size_t n, size_t size) { return calloc(n, size); }
static void default_free(void *p) { free(p); }

static void report_once(CtlReport report, void *ctx, const char *message)
{
    if (report != NULL)
        report(ctx, message);
}

CtlInstance *ctl_create(const CtlParams *p, CtlAlloc alloc, CtlFree dealloc,
                        CtlReport report, void *ctx)
{
    CtlConfig cfg;
    CtlInstance *inst;
    size_t n, doubles;
    if (ctl_check_parse(p, &cfg, report, ctx) != 0)
        return NULL;
    if (alloc == NULL || dealloc == NULL) {
        alloc = default_alloc;
        dealloc = default_free;
    }
    n = cfg.n_rules;
    doubles = ctl_estimator_doubles(n) + 4 * CTL_PADDED(n) + CTL_ALIGNMENT / sizeof(double);
    inst = (CtlInstance *)alloc(1, sizeof(CtlInstance));
    if (inst == NULL) {
        report_once(report, ctx, "Out of memory: the controller instance was not created.");
        return NULL;
    }
    memset(inst, 0, sizeof *inst);
    inst->block = (double *)alloc(doubles, sizeof(double));
    if (inst->block == NULL) {
        report_once(report, ctx, "Out of memory for the controller's matrices: the "
                                 "instance was not created.");
        dealloc(inst);
        return NULL;
    }
    /* a block of doubles is 8-byte aligned: up to three doubles more make it 32 */
    inst->mem = inst->block + ((CTL_ALIGNMENT - ((uintptr_t)(void *)inst->block
                                                 % CTL_ALIGNMENT)) % CTL_ALIGNMENT)
                                  / sizeof(double);
    inst->alloc = alloc;
    inst->dealloc = dealloc;
    inst->params = *p;
    inst->cfg = cfg;
    inst->n = n;
    ctl_basis_init(&inst->basis, &cfg, p->fls_width);
    ctl_estimator_bind(&inst->est, n, inst->mem);
    inst->Phi_rows = inst->mem + ctl_estimator_doubles(n);
    inst->est.law = cfg.law;
    inst->est.avx2 = ctl_kernels_avx2();
    inst->est.ab2 = cfg.ab2;
    inst->est.Gamma = p->Gamma;
    inst->est.L = p->L;
    inst->est.nu = p->nu;
    inst->est.sigma_m = p->sigma_m;
    inst->est.W_max = p->W_max;
    inst->est.O_epsilon = p->O_epsilon;
    ctl_reset(inst);
    return inst;
}

void ctl_free(CtlInstance *inst)
{
    CtlFree dealloc;
    if (inst == NULL)
        return;
    dealloc = inst->dealloc;
    if (inst->hist != NULL)
        dealloc(inst->hist);
    dealloc(inst->block);
    dealloc(inst);
}

void ctl_reset(CtlInstance *inst)
{
    size_t i;
    if (inst == NULL)
        return;
    inst->configured = 0; /* and what the first step fixes */
    inst->h = inst->a = inst->b0 = inst->b1 = inst->b1_held = inst->hist_fraction = 0.0;
    inst->est.decay = inst->est.weight = inst->est.h_Gamma = 0.0;
    inst->pe_check_steps = 0;
    inst->hist_whole = 0;
    inst->k = 0;
    inst->U = inst->r_f = inst->Ntilde_f = inst->S_f = inst->Udot_f = 0.0;
    inst->e1 = inst->S = inst->Sdot = inst->e_u = inst->U_tau = 0.0;
    inst->r = inst->Ntilde = inst->V = inst->Udot = inst->Udot_applied = 0.0;
    inst->saturated = 0;
    inst->Phi = inst->Phi_rows; /* the rows in their first turn */
    inst->Phi_prev = inst->Phi + CTL_PADDED(inst->n);
    inst->Phi_f = inst->Phi_prev + CTL_PADDED(inst->n);
    inst->Phi_f_prev = inst->Phi_f + CTL_PADDED(inst->n);
    memset(inst->Phi_rows, 0, 4 * CTL_PADDED(inst->n) * sizeof(double));
    if (inst->hist != NULL)
        memset(inst->hist, 0, inst->hist_size * sizeof(double));
    inst->hist_head = 0;
    ctl_estimator_reset(&inst->est, inst->params.W_hat_initial);
    memset(inst->out, 0, sizeof inst->out);
    inst->out[6] = inst->est.W_norm; /* W_norm = |W_hat(0)|, as the slave's initialize */
    for (i = 0; i < inst->n && i < CTL_N_WEIGHT_OUTPUTS; ++i)
        inst->out[CTL_N_DIAGNOSTICS + i] = inst->params.W_hat_initial;
    inst->message[0] = '\0';
}

size_t ctl_n_rules(const CtlInstance *inst) { return inst ? inst->n : 0; }
double ctl_step_size(const CtlInstance *inst) { return inst && inst->configured ? inst->h : 0.0; }
const char *ctl_message(const CtlInstance *inst) { return inst ? inst->message : ""; }

void ctl_outputs(const CtlInstance *inst, double *out)
{
    if (inst != NULL && out != NULL)
        memcpy(out, inst->out, sizeof inst->out);
}

void ctl_weights(const CtlInstance *inst, double *out)
{
    if (inst != NULL && out != NULL)
        memcpy(out, inst->est.W, inst->n * sizeof(double));
}

int ctl_configure(CtlInstance *inst, double h)
{
    const CtlParams *p = &inst->params;
    const double delay = p->tau_nominal + p->coupling_delay_steps * h;
    const double checks = ctl_round_half_even(p->pe_check_interval / h);
    size_t whole, size;
    double fraction;
    if (ctl_split_delay(delay, h, &whole, &fraction) != 0
        || whole > ((size_t)-1) / sizeof(double) - 2) {
        snprintf(inst->message, sizeof inst->message, "The compensator delay %g s is too "
                 "many steps of %g s to store.", delay, h);
        return -1;
    }
    size = whole + 2;
    if (inst->hist == NULL || inst->hist_size != size) {
        double *hist = (double *)inst->alloc(size, sizeof(double));
        if (hist == NULL) {
            snprintf(inst->message, sizeof inst->message, "Out of memory for the history of "
                     "%lu samples of U that the compensator delay %g s needs.",
                     (unsigned long)size, delay);
            return -1;
        }
        if (inst->hist != NULL)
            inst->dealloc(inst->hist);
        inst->hist = hist;
    }
    memset(inst->hist, 0, size * sizeof(double));
    inst->hist_size = size;
    inst->hist_whole = whole;
    inst->hist_fraction = fraction;
    inst->hist_head = size - 1;
    inst->h = h;
    ctl_lowpass(p->kappa, h, inst->cfg.filter_zoh, &inst->a, &inst->b0, &inst->b1);
    {
        double a_held, b0_held; /* Udot is held over the step: its filter is zoh */
        ctl_lowpass(p->kappa, h, 1, &a_held, &b0_held, &inst->b1_held);
    }
    ctl_forgetting(p->ell, h, &inst->est.decay, &inst->est.weight);
    inst->est.h_Gamma = h * p->Gamma;
    inst->pe_check_steps = checks < 1.0 ? 1u
                           : checks < 1.8e19 ? (unsigned long long)checks : 18000000000000000000ull;
    inst->configured = 1;
    return 0;
}

/* (i + 1) mod size for i < size, by a comparison instead of a division */
static size_t next_index(size_t i, size_t size) { return i + 1 == size ? 0 : i + 1; }

/* U(t_k - tau) = (1 - f) U_k-n + f U_k-n-1 (delay.py), the two oldest samples */
static double delayed(const CtlInstance *inst)
{
    const size_t oldest = next_index(inst->hist_head, inst->hist_size);
    const double older = inst->hist[oldest],
                 old = inst->hist[next_index(oldest, inst->hist_size)];
    if (inst->hist_fraction == 0.0)
        return old;
    return (1.0 - inst->hist_fraction) * old + inst->hist_fraction * older;
}

int ctl_step(CtlInstance *inst, double x1, double x2, double x2dot, double h)
{
    const CtlParams *p;
    double *swap, signals[CTL_N_SIGNALS];
    double K, Lambda, m_s, inv_m_s, U, e1, S, Sdot, U_tau, e_u, r, Ntilde, V, Udot, rate,
        U_next, Udot_applied, U_max;
    double r_f, Ntilde_f, S_f, Udot_f;
    unsigned long long k;
    int saturated = 0;
    size_t i, n;
    if (inst == NULL)
        return CTL_ERROR;
    p = &inst->params;
    n = inst->n;
    inst->message[0] = '\0';
    if (!(isfinite(h) && h > 0.0)) {
        snprintf(inst->message, sizeof inst->message, "The step size must be a finite number "
                 "> 0 s, got %g.", h);
        return CTL_ERROR;
    }
    if (!(isfinite(x1) && isfinite(x2) && isfinite(x2dot))) {
        snprintf(inst->message, sizeof inst->message, "Non-finite sensor input "
                 "(body_displacement, body_velocity, body_acceleration) = (%g, %g, %g); the "
                 "step is discarded and the last force command is held.", x1, x2, x2dot);
        return CTL_DISCARD;
    }
    if (!inst->configured) {
        if (ctl_configure(inst, h) != 0)
            return CTL_ERROR;
    } else if (h != inst->h && !(fabs(h - inst->h) <= STEP_SIZE_RELATIVE_TOLERANCE
                                 * (fabs(h) > inst->h ? fabs(h) : inst->h))) {
        snprintf(inst->message, sizeof inst->message, "The step size %.17g s differs from the "
                 "fixed step size %.17g s of the first step (the filters are discretised for "
                 "it).", h, inst->h);
        return CTL_ERROR;
    }
    h = inst->h;
    K = p->K;
    Lambda = p->Lambda;
    m_s = p->m_s_nominal;
    inv_m_s = 1.0 / m_s;
    U_max = p->U_max > 0.0 ? p->U_max : HUGE_VAL; /* 0 switches the limit off */
    U = inst->U;
    k = inst->k;

    e1 = x1;                                       /* (12) */
    S = K * e1 + x2;                               /* (13), e1dot = x2 */
    Sdot = K * x2 + x2dot;
    U_tau = delayed(inst);
    e_u = p->delay_compensation ? (U - U_tau) * inv_m_s : 0.0; /* (14) */
    r = Sdot + Lambda * S + e_u;                   /* (15) */
    Ntilde = K * x2dot + Lambda * Sdot + S + r;    /* (19) */
    swap = inst->Phi_prev;                         /* Phi_k-1 <- Phi, Phi_k into the other */
    inst->Phi_prev = inst->Phi;
    inst->Phi = swap;
    swap = inst->Phi_f_prev;                       /* the same for Phi_f */
    inst->Phi_f_prev = inst->Phi_f;
    inst->Phi_f = swap;
    signals[CTL_SIG_X1] = x1;
    signals[CTL_SIG_X2] = x2;
    signals[CTL_SIG_X2DOT] = x2dot;
    signals[CTL_SIG_S] = S;
    signals[CTL_SIG_SDOT] = Sdot;
    ctl_basis_evaluate(&inst->basis, signals, inst->Phi); /* (7)-(9) */

    r_f = inst->r_f;
    Ntilde_f = inst->Ntilde_f;
    S_f = inst->S_f;
    Udot_f = inst->Udot_f;
    if (k) { /* filters (26) from t_k-1 to t_k */
        const double a = inst->a, b0 = inst->b0, b1 = inst->b1;
        r_f = a * r_f + b0 * r + b1 * inst->r;
        Ntilde_f = a * Ntilde_f + b0 * Ntilde + b1 * inst->Ntilde;
        S_f = a * S_f + b0 * S + b1 * inst->S;
        Udot_f = a * Udot_f + inst->b1_held * inst->Udot_applied;
        ctl_combine3(inst->est.avx2, inst->Phi_f, a, inst->Phi_f_prev, b1, inst->Phi_prev,
                     b0, inst->Phi, n);
    } else { /* Phi_f stays at its initial 0 */
        memcpy(inst->Phi_f, inst->Phi_f_prev, n * sizeof(double));
    }
    V = (r - r_f) * (1.0 / p->kappa) - Ntilde_f - Udot_f * inv_m_s + S_f + r_f; /* (28) */
    if (k && inst->cfg.ab2)                        /* (28), H and G to t_k */
        ctl_estimator_accumulate_midpoint(&inst->est, inst->Phi_f_prev, inst->Phi_f, V,
                                          inst->V);
    else if (k)
        ctl_estimator_accumulate(&inst->est, inst->Phi_f, V);

    Udot = -m_s * (ctl_dot_kernel(inst->est.avx2, inst->est.W, inst->Phi, n)
                   + (p->k_s + 1.0) * r); /* (24) */
    ctl_estimator_update(&inst->est, inst->Phi, r); /* (31)-(32), W_hat to t_k+1 */
    if (k % inst->pe_check_steps == 0)
        ctl_estimator_refresh_lambda_min(&inst->est); /* Remark 5 */

    rate = Udot;                                   /* (23): Euler, or Adams-Bashforth */
    if (k && inst->cfg.ab2)
        rate = AB2_NEW * Udot + AB2_OLD * inst->Udot;
    U_next = U + h * rate;
    Udot_applied = rate;
    if (U_next > U_max || U_next < -U_max) {       /* conditional integration */
        U_next = copysign(U_max, U_next);
        Udot_applied = (U_next - U) / h;
        saturated = 1;
    }

    inst->r_f = r_f;
    inst->Ntilde_f = Ntilde_f;
    inst->S_f = S_f;
    inst->Udot_f = Udot_f;
    inst->e1 = e1;
    inst->S = S;
    inst->Sdot = Sdot;
    inst->e_u = e_u;
    inst->U_tau = U_tau;
    inst->r = r;
    inst->Ntilde = Ntilde;
    inst->V = V;
    inst->Udot = Udot;
    inst->Udot_applied = Udot_applied;
    inst->saturated = saturated;
    inst->U = U_next;
    inst->hist_head = next_index(inst->hist_head, inst->hist_size);
    inst->hist[inst->hist_head] = U_next;
    inst->k = k + 1;
    if (!(isfinite(U_next) && isfinite(inst->est.O_norm))) {
        snprintf(inst->message, sizeof inst->message, "The controller produced a non-finite "
                 "value at step %llu: U = %g, |O| = %g. The step is discarded and the last "
                 "force command is held.", k + 1, U_next, inst->est.O_norm);
        return CTL_DISCARD;
    }
    inst->out[0] = U_next;
    inst->out[1] = Udot;
    inst->out[2] = S;
    inst->out[3] = r;
    inst->out[4] = e_u;
    inst->out[5] = V;
    inst->out[6] = inst->est.W_norm;
    inst->out[7] = inst->est.O_norm;
    inst->out[8] = inst->est.lambda_min_H;
    for (i = 0; i < n && i < CTL_N_WEIGHT_OUTPUTS; ++i)
        inst->out[CTL_N_DIAGNOSTICS + i] = inst->est.W[i];
    return CTL_OK;
}
