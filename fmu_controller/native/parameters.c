/*
 * parameters.c - start values, text parsing and checks of the controller parameters:
 * the C counterpart of ControllerParameters.validate() (fmu_controller/parameters.py)
 * and of SuspensionController.controller_parameters() (the slave's parsing of the text
 * parameters, U_max >= 0 with 0 = off, coupling_delay_steps >= 0). Every problem is
 * reported as one sentence naming the parameter, its value and its allowed range. The
 * three list parameters are read in parameter_lists.c.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl_internal.h"

static const char *const LAWS[] = {"ft", "emod", "sigma", "gradient", "frozen"};
static const char *const HOLDS[] = {"foh", "zoh"};
static const char *const INTEGRATORS[] = {"ab2", "euler"};
#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

#define FIELD(name, type) {#name, type, offsetof(CtlParams, name)}
static const CtlParamField FIELDS[CTL_N_PARAMS] = {
    FIELD(K, CTL_REAL), FIELD(Lambda, CTL_REAL), FIELD(k_s, CTL_REAL),
    FIELD(kappa, CTL_REAL), FIELD(ell, CTL_REAL), FIELD(Gamma, CTL_REAL), FIELD(L, CTL_REAL),
    FIELD(m_s_nominal, CTL_REAL), FIELD(tau_nominal, CTL_REAL),
    FIELD(coupling_delay_steps, CTL_INTEGER), FIELD(law, CTL_STRING),
    FIELD(delay_compensation, CTL_BOOLEAN), FIELD(nu, CTL_REAL), FIELD(sigma_m, CTL_REAL),
    FIELD(fls_inputs, CTL_STRING), FIELD(fls_centres, CTL_STRING),
    FIELD(fls_width, CTL_REAL), FIELD(fls_input_scaling, CTL_STRING),
    FIELD(W_hat_initial, CTL_REAL), FIELD(W_max, CTL_REAL), FIELD(O_epsilon, CTL_REAL),
    FIELD(U_max, CTL_REAL), FIELD(pe_check_interval, CTL_REAL),
    FIELD(filter_hold, CTL_STRING), FIELD(integrator, CTL_STRING)};
#undef FIELD

const CtlParamField *ctl_param_field(size_t i)
{
    return i < CTL_N_PARAMS ? &FIELDS[i] : NULL;
}

static void set_text(char *dst, const char *src)
{
    strncpy(dst, src, CTL_TEXT_SIZE - 1);
    dst[CTL_TEXT_SIZE - 1] = '\0';
}

void ctl_params_default(CtlParams *p)
{
    memset(p, 0, sizeof *p);
    p->K = 10.0;
    p->Lambda = 10.0;
    p->k_s = 100.0;
    p->kappa = 0.001;
    p->ell = 1.0;
    p->Gamma = 30.0;
    p->L = 0.01;
    p->m_s_nominal = 600.0;
    p->tau_nominal = 0.04;
    p->coupling_delay_steps = 1;
    set_text(p->law, "ft");
    p->delay_compensation = 1;
    p->nu = 5.0e-4;
    p->sigma_m = 1.0 / 300.0;
    set_text(p->fls_inputs, "x1,x2,x2dot");
    set_text(p->fls_centres, "-4,-3,3,4");
    p->fls_width = 80.0;
    set_text(p->fls_input_scaling, "1,1,1");
    p->W_hat_initial = 0.0;
    p->W_max = 2000.0;
    p->O_epsilon = 1.0e-6;
    p->U_max = 0.0;
    p->pe_check_interval = 0.1;
    set_text(p->filter_hold, "foh");
    set_text(p->integrator, "ab2");
}

int ctl_params_set_text(CtlParams *p, const char *name, const char *value)
{
    char *dst;
    size_t length;
    if (p == NULL || name == NULL || value == NULL)
        return -1;
    if (strcmp(name, "law") == 0) dst = p->law;
    else if (strcmp(name, "fls_inputs") == 0) dst = p->fls_inputs;
    else if (strcmp(name, "fls_centres") == 0) dst = p->fls_centres;
    else if (strcmp(name, "fls_input_scaling") == 0) dst = p->fls_input_scaling;
    else if (strcmp(name, "filter_hold") == 0) dst = p->filter_hold;
    else if (strcmp(name, "integrator") == 0) dst = p->integrator;
    else return -1;
    length = strlen(value);
    if (length >= CTL_TEXT_SIZE) {
        memcpy(dst, value, CTL_TEXT_SIZE); /* no NUL: "too long", reported by the check */
        return 1;
    }
    memcpy(dst, value, length + 1);
    return 0;
}

/* --- number formatting as Python's repr(float) ------------------------------------ */
void ctl_format_double(char *out, size_t size, double v)
{
    char digits[40];
    int precision, exponent;
    if (isnan(v)) { snprintf(out, size, "nan"); return; }
    if (isinf(v)) { snprintf(out, size, v > 0 ? "inf" : "-inf"); return; }
    for (precision = 1; precision <= 17; ++precision) { /* shortest round trip */
        snprintf(digits, sizeof digits, "%.*e", precision - 1, v);
        if (strtod(digits, NULL) == v)
            break;
    }
    exponent = atoi(strchr(digits, 'e') + 1);
    if (exponent < -4 || exponent >= 16) { /* repr: 1e-05, 1.5e+16 */
        char mantissa[40];
        size_t m = (size_t)(strchr(digits, 'e') - digits);
        memcpy(mantissa, digits, m);
        mantissa[m] = '\0';
        snprintf(out, size, "%se%c%02d", mantissa, exponent < 0 ? '-' : '+', abs(exponent));
    } else {
        int decimals = precision - 1 - exponent;
        snprintf(out, size, "%.*f", decimals > 0 ? decimals : 0, v);
        if (decimals <= 0 && strlen(out) + 2 < size)
            strcat(out, ".0"); /* repr: 10.0 */
    }
}

/* --- problems --------------------------------------------------------------------------- */
void ctl_problem(CtlProblems *pr, const char *format, ...)
{
    char message[CTL_MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    pr->count += 1;
    if (pr->report != NULL)
        pr->report(pr->ctx, message);
}

/* "Parameter name = value is out of range: meaning must be allowed." */
static void check_number(CtlProblems *pr, const char *name, double value, const char *meaning,
                         int positive)
{
    const int ok = isfinite(value) && (positive ? value > 0.0 : value >= 0.0);
    if (!ok) {
        char text[40];
        ctl_format_double(text, sizeof text, value);
        ctl_problem(pr, "Parameter %s = %s is out of range: %s must be %s.", name, text, meaning,
                positive ? "a finite number > 0" : "a finite number >= 0");
    }
}

static int terminated(CtlProblems *pr, const char *name, const char *text)
{
    if (memchr(text, '\0', CTL_TEXT_SIZE) != NULL)
        return 1;
    ctl_problem(pr, "Parameter %s is longer than %d characters: this C build keeps at most that.",
            name, CTL_TEXT_SIZE - 1);
    return 0;
}

static int check_choice(CtlProblems *pr, const char *name, const char *value,
                        const char *const *choices, size_t n, const char *meaning)
{
    char listed[128] = "";
    size_t i;
    for (i = 0; i < n; ++i)
        if (strcmp(value, choices[i]) == 0)
            return (int)i;
    for (i = 0; i < n; ++i) {
        strcat(listed, i ? ", '" : "'");
        strcat(listed, choices[i]);
        strcat(listed, "'");
    }
    ctl_problem(pr, "Parameter %s = '%s' is unknown: %s must be one of %s.", name, value, meaning,
            listed);
    return -1;
}

int ctl_check_parse(const CtlParams *p, CtlConfig *cfg, CtlReport report, void *ctx)
{
    static const struct { const char *name; size_t offset; const char *meaning; int positive; }
    NUMBERS[] = {
        {"K", offsetof(CtlParams, K), "the gain of S (13) [1/s]", 1},
        {"Lambda", offsetof(CtlParams, Lambda), "the gain of r (15) [1/s]", 1},
        {"k_s", offsetof(CtlParams, k_s), "the feedback gain of (24) [1/s]", 1},
        {"kappa", offsetof(CtlParams, kappa), "the filter time constant of (26) [s]", 1},
        {"ell", offsetof(CtlParams, ell), "the forgetting rate of H and G (28) [1/s]", 1},
        {"m_s_nominal", offsetof(CtlParams, m_s_nominal), "the nominal sprung mass [kg]", 1},
        {"fls_width", offsetof(CtlParams, fls_width), "the Gaussian width sigma of (7)", 1},
        {"O_epsilon", offsetof(CtlParams, O_epsilon), "the guard of O/|O| in (32) [m/s^2]", 1},
        {"pe_check_interval", offsetof(CtlParams, pe_check_interval),
         "the lambda_min(H) check interval [s]", 1},
        {"Gamma", offsetof(CtlParams, Gamma), "the adaptation gain of (31) [1/s^2]", 0},
        {"L", offsetof(CtlParams, L), "the leakage gain of (32) [-]", 0},
        {"nu", offsetof(CtlParams, nu), "the e-modification gain [s^3/m]", 0},
        {"sigma_m", offsetof(CtlParams, sigma_m), "the sigma-modification gain [s]", 0},
        {"tau_nominal", offsetof(CtlParams, tau_nominal), "the nominal input delay [s]", 0},
    };
    CtlConfig local;
    CtlProblems pr;
    size_t i, n_inputs = 0, n_sets = 0;
    int centres_ok = 0, scaling_ok = 0, law = -1, hold = -1, integrator = -1;
    char text[40], text2[40];
    if (cfg == NULL)
        cfg = &local;
    memset(cfg, 0, sizeof *cfg);
    pr.report = report;
    pr.ctx = ctx;
    pr.count = 0;
    if (p == NULL) {
        ctl_problem(&pr, "The controller parameters are missing (NULL).");
        return pr.count;
    }
    if (p->coupling_delay_steps < 0)
        ctl_problem(&pr, "Parameter coupling_delay_steps = %d is out of range: it must be an "
                "integer >= 0.", p->coupling_delay_steps);
    if (!(p->U_max >= 0.0)) {
        ctl_format_double(text, sizeof text, p->U_max);
        ctl_problem(&pr, "Parameter U_max = %s is out of range: the force limit must be >= 0 N "
                "(0 switches it off).", text);
    }
    for (i = 0; i < COUNT(NUMBERS); ++i)
        check_number(&pr, NUMBERS[i].name,
                     *(const double *)((const char *)p + NUMBERS[i].offset),
                     NUMBERS[i].meaning, NUMBERS[i].positive);
    if (!(p->W_max > 0.0)) {
        ctl_format_double(text, sizeof text, p->W_max);
        ctl_problem(&pr, "Parameter W_max = %s is out of range: the projection radius [m/s^3] "
                "must be a number > 0 (inf switches it off).", text);
    }
    if (terminated(&pr, "law", p->law))
        law = check_choice(&pr, "law", p->law, LAWS, COUNT(LAWS), "the adaptive law");
    if (terminated(&pr, "filter_hold", p->filter_hold))
        hold = check_choice(&pr, "filter_hold", p->filter_hold, HOLDS, COUNT(HOLDS),
                            "the filter discretisation");
    if (terminated(&pr, "integrator", p->integrator))
        integrator = check_choice(&pr, "integrator", p->integrator, INTEGRATORS,
                                  COUNT(INTEGRATORS),
                                  "the discretisation of (23), (28) and (31)");
    if (terminated(&pr, "fls_inputs", p->fls_inputs))
        n_inputs = ctl_parse_inputs(&pr, p->fls_inputs, cfg);
    if (terminated(&pr, "fls_centres", p->fls_centres))
        n_sets = ctl_parse_centres(&pr, p->fls_centres, n_inputs, cfg, &centres_ok);
    if (terminated(&pr, "fls_input_scaling", p->fls_input_scaling))
        scaling_ok = ctl_parse_scaling(&pr, p->fls_input_scaling, n_inputs, cfg);
    cfg->n_rules = 0;
    if (centres_ok && n_sets <= CTL_MAX_INPUTS) {
        double rules = 1.0;
        for (i = 0; i < n_sets; ++i)
            rules *= (double)cfg->n_centres[i];
        if (rules > CTL_MAX_RULES) {
            ctl_format_double(text, sizeof text, rules);
            ctl_problem(&pr, "Parameter fls_centres = '%s' gives %.0f rules: this C build takes "
                    "at most %d.", p->fls_centres, rules, CTL_MAX_RULES);
            centres_ok = 0;
        } else {
            cfg->n_rules = (size_t)rules;
        }
    }
    if (!isfinite(p->W_hat_initial)) {
        ctl_format_double(text, sizeof text, p->W_hat_initial);
        ctl_problem(&pr, "Parameter W_hat_initial = %s is not finite: every initial weight must "
                "be a finite number [m/s^3].", text);
    } else if (centres_ok) {
        double sum = 0.0, norm;
        for (i = 0; i < cfg->n_rules; ++i)
            sum += p->W_hat_initial * p->W_hat_initial;
        norm = sqrt(sum);
        if (norm > p->W_max) {
            ctl_format_double(text2, sizeof text2, p->W_max);
            ctl_problem(&pr, "Parameter W_hat_initial has norm %.6g: it must lie in the "
                    "projection ball, norm <= W_max = %s.", norm, text2);
        }
    }
    cfg->law = law;
    cfg->filter_zoh = hold == 1;
    cfg->ab2 = integrator == 0;
    cfg->n_inputs = n_inputs;
    (void)scaling_ok;
    return pr.count;
}

int ctl_params_check(const CtlParams *p, CtlReport report, void *ctx)
{
    return ctl_check_parse(p, NULL, report, ctx);
}

size_t ctl_params_n_rules(const CtlParams *p)
{
    CtlConfig cfg;
    return ctl_check_parse(p, &cfg, NULL, NULL) == 0 ? cfg.n_rules : 0;
}
