/*
 * suspension_controller_fmu.c - the SuspensionController FMU: the glue between the shared
 * FMI 2.0 layer (fmu_common/native) and the controller's C core (../controller.h), the C
 * counterpart of fmu_controller/suspension_controller_slave.py. It copies parameters,
 * inputs and outputs by the value references that cosim/build/native.py generates from the
 * slave's Variable table (fmu_variables.h); the core does the rest (the parameter check,
 * the compensator delay tau_nominal + coupling_delay_steps h, the step, the state).
 */
#include <stdlib.h>
#include <string.h>

#include "controller.h"
#include "fmu_model.h"
#include "fmu_variables.h"

typedef struct {
    CtlInstance *ctl;
    double x1, x2, x2dot;             /* the sensor inputs of the coming step */
    size_t out_vr[CTL_N_OUTPUTS];     /* value reference of each output of ctl_outputs */
    int out_run;                      /* 1: out_vr[i] = out_vr[0] + i for every i */
} Controller;

static void parameters(const FmuValue *v, CtlParams *p) {
    ctl_params_default(p);
    p->K = v[VR_K].real;
    p->Lambda = v[VR_Lambda].real;
    p->k_s = v[VR_k_s].real;
    p->kappa = v[VR_kappa].real;
    p->ell = v[VR_ell].real;
    p->Gamma = v[VR_Gamma].real;
    p->L = v[VR_L].real;
    p->m_s_nominal = v[VR_m_s_nominal].real;
    p->tau_nominal = v[VR_tau_nominal].real;
    p->coupling_delay_steps = v[VR_coupling_delay_steps].integer;
    p->delay_compensation = v[VR_delay_compensation].integer;
    p->nu = v[VR_nu].real;
    p->sigma_m = v[VR_sigma_m].real;
    p->fls_width = v[VR_fls_width].real;
    p->W_hat_initial = v[VR_W_hat_initial].real;
    p->W_max = v[VR_W_max].real;
    p->O_epsilon = v[VR_O_epsilon].real;
    p->U_max = v[VR_U_max].real;
    p->pe_check_interval = v[VR_pe_check_interval].real;
    /* A text longer than the core's buffer is left without its NUL: the check reports it. */
    ctl_params_set_text(p, "law", v[VR_law].string);
    ctl_params_set_text(p, "fls_inputs", v[VR_fls_inputs].string);
    ctl_params_set_text(p, "fls_centres", v[VR_fls_centres].string);
    ctl_params_set_text(p, "fls_input_scaling", v[VR_fls_input_scaling].string);
    ctl_params_set_text(p, "filter_hold", v[VR_filter_hold].string);
    ctl_params_set_text(p, "integrator", v[VR_integrator].string);
}

static int check(const FmuValue *values, FmuReport report, void *ctx) {
    CtlParams p;
    parameters(values, &p);
    return ctl_params_check(&p, report, ctx);
}

/* The value reference of every output of ctl_outputs, found by name in the table: 0, or -1
 * (reported) if the core and the table do not name the same outputs. */
static int map_outputs(Controller *c, FmuReport report, void *ctx) {
    size_t i, j, n_table = 0;
    for (j = 0; j < FMU_N_VARIABLES; ++j) n_table += FMU_VARIABLES[j].causality == FMU_OUTPUT;
    if (n_table != CTL_N_OUTPUTS) {
        report(ctx, "the controller core and the variable table have different outputs.");
        return -1;
    }
    for (i = 0; i < CTL_N_OUTPUTS; ++i) {
        const char *name = ctl_output_name(i);
        for (j = 0; j < FMU_N_VARIABLES; ++j)
            if (FMU_VARIABLES[j].causality == FMU_OUTPUT && strcmp(FMU_VARIABLES[j].name, name) == 0)
                break;
        if (j == FMU_N_VARIABLES) {
            report(ctx, "an output of the controller core is not in the variable table.");
            return -1;
        }
        c->out_vr[i] = j;
    }
    c->out_run = 1;
    for (i = 1; i < CTL_N_OUTPUTS; ++i) c->out_run &= c->out_vr[i] == c->out_vr[0] + i;
    return 0;
}

static void destroy(void *core) {
    Controller *c = (Controller *)core;
    if (c == NULL) return;
    ctl_free(c->ctl);
    free(c);
}

static void *create(const FmuValue *values, FmuReport report, void *ctx) {
    CtlParams p;
    Controller *c = (Controller *)calloc(1, sizeof(Controller));
    if (c == NULL) {
        report(ctx, "no memory for the controller.");
        return NULL;
    }
    parameters(values, &p);
    if (map_outputs(c, report, ctx) != 0 ||
        (c->ctl = ctl_create(&p, NULL, NULL, report, ctx)) == NULL) {
        destroy(c);
        return NULL;
    }
    return c;
}

static void set_inputs(void *core, const FmuValue *v) {
    Controller *c = (Controller *)core;
    c->x1 = v[VR_body_displacement].real;
    c->x2 = v[VR_body_velocity].real;
    c->x2dot = v[VR_body_acceleration].real;
}

static int step(void *core, double t, double h, FmuReport report, void *ctx) {
    Controller *c = (Controller *)core;
    const int status = ctl_step(c->ctl, c->x1, c->x2, c->x2dot, h);
    (void)t;
    if (status == CTL_OK) return FMU_MODEL_OK;
    report(ctx, ctl_message(c->ctl));
    if (status == CTL_DISCARD) {
        report(ctx, "The step is discarded and the last force command is held.");
        return FMU_MODEL_DISCARD;
    }
    return FMU_MODEL_ERROR;
}

static void get_outputs(const void *core, FmuValue *v) {
    const Controller *c = (const Controller *)core;
    double y[CTL_N_OUTPUTS];
    size_t i;
    ctl_outputs(c->ctl, y);
    if (c->out_run) { /* the table's order (as generated): no index per output */
        v += c->out_vr[0];
        for (i = 0; i + 3 < CTL_N_OUTPUTS; i += 4) {
            v[i].real = y[i];
            v[i + 1].real = y[i + 1];
            v[i + 2].real = y[i + 2];
            v[i + 3].real = y[i + 3];
        }
        for (; i < CTL_N_OUTPUTS; ++i) v[i].real = y[i];
        return;
    }
    for (i = 0; i < CTL_N_OUTPUTS; ++i) v[c->out_vr[i]].real = y[i];
}

static size_t state_size(const void *core) {
    const Controller *c = (const Controller *)core;
    return 3 * sizeof(double) + ctl_state_size(c->ctl);
}

static size_t state_save(const void *core, void *buf, size_t size) {
    const Controller *c = (const Controller *)core;
    const double x[3] = {c->x1, c->x2, c->x2dot};
    size_t n;
    if (size < sizeof x) return 0;
    n = ctl_state_save(c->ctl, (char *)buf + sizeof x, size - sizeof x);
    if (n == 0) return 0;
    memcpy(buf, x, sizeof x);
    return sizeof x + n;
}

static int state_load(void *core, const void *buf, size_t size, FmuReport report, void *ctx) {
    Controller *c = (Controller *)core;
    double x[3];
    if (size < sizeof x ||
        ctl_state_load(c->ctl, (const char *)buf + sizeof x, size - sizeof x) != CTL_OK) {
        report(ctx, size < sizeof x ? "the controller's state is cut short."
                                    : ctl_message(c->ctl));
        return FMU_MODEL_ERROR;
    }
    memcpy(x, buf, sizeof x);
    c->x1 = x[0], c->x2 = x[1], c->x2dot = x[2];
    return FMU_MODEL_OK;
}

const FmuModel FMU_MODEL = {
    FMU_IDENTIFIER, FMU_GUID, FMU_VARIABLES, FMU_N_VARIABLES, FMU_VARIABLE_STEP,
    check, create, destroy, set_inputs, step, get_outputs, state_size, state_save, state_load,
    0, /* checks_declared_ranges */
};
