/*
 * controller.h - the numerical core of the SuspensionController in C99, FMI-free.
 *
 * The C counterpart of fmu_controller/core.py (with adaptation.py, filters.py, fls.py,
 * delay.py, parameters.py) and of what fmu_controller/suspension_controller_slave.py does
 * per step. The Python core is the specification; tests/native/test_controller_core_b2b.py
 * compares the two. Only libc and libm; no global mutable state: every instance owns all
 * its memory, taken from the allocation functions given to ctl_create, so instances are
 * independent and may run on different threads.
 *
 * Life cycle (the FMI glue maps these onto FMI 2 calls):
 *   CtlParams p; ctl_params_default(&p);          start values of the Variable table
 *   p.K = ...; ctl_params_set_text(&p, "law", "emod");
 *   ctl_params_check(&p, report, ctx);            number of problems, each one reported
 *   CtlInstance *c = ctl_create(&p, alloc, dealloc, report, ctx);   NULL if refused
 *   ctl_outputs(c, out);                          initial outputs (before any step)
 *   ctl_step(c, x1, x2, x2dot, h);                CTL_OK / CTL_DISCARD / CTL_ERROR
 *   ctl_outputs(c, out);                          the outputs after the step
 *   ctl_state_size / ctl_state_save / ctl_state_load;  ctl_reset;  ctl_free(c)
 *
 * Messages given to a report function are one sentence each, may contain any character
 * of the parameter texts (including '%'): a printf-style logger must receive them as an
 * argument ("%s"), never as the format.
 */
#ifndef FTSC_CONTROLLER_H
#define FTSC_CONTROLLER_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Linkage of the API functions: nothing (exported) unless defined before this header.
 *  An FMU build defines it as __attribute__((visibility("hidden"))) where the compiler
 *  has it, so that its binary exports only the FMI functions and two FMUs in one process
 *  never bind to each other's core. */
#ifndef CTL_API
#define CTL_API
#endif

/* --- sizes ------------------------------------------------------------------------ */
/** Size of each text parameter buffer, including the terminating NUL. A buffer with no
 *  NUL in it means "the text was longer"; ctl_params_check reports it. */
#define CTL_TEXT_SIZE 512
/** FLS input signals there are (x1, x2, x2dot, S, Sdot): at most this many inputs. */
#define CTL_MAX_INPUTS 5
/** Largest number of rules (product of the centre counts) an instance accepts; the
 *  matrix of (28) takes (n+1)^2 doubles (134 MB at this bound). Python has no bound. */
#define CTL_MAX_RULES 4096
/** Largest number of centres over all inputs together. */
#define CTL_MAX_CENTRES 1024
/** Diagnostic outputs before the weights, see ctl_outputs. */
#define CTL_N_DIAGNOSTICS 9
/** W_hat[i] outputs of the Variable table (the first 64 weights of a larger FLS). */
#define CTL_N_WEIGHT_OUTPUTS 64
/** Length of the array ctl_outputs writes. */
#define CTL_N_OUTPUTS (CTL_N_DIAGNOSTICS + CTL_N_WEIGHT_OUTPUTS)

/* --- status codes ------------------------------------------------------------------ */
enum {
    CTL_OK = 0,      /**< the step was taken, the outputs are new */
    CTL_DISCARD = 1, /**< non-finite input (state unchanged) or a non-finite value arose
                          in the step (divergence: the state moved and is no longer
                          meaningful; load a saved state or reset); outputs held */
    CTL_ERROR = 2    /**< refused: another step size than the first, a step size that is
                          not finite and > 0, a history that cannot be allocated, or a bad
                          argument (NULL); nothing changed */
};

/* --- parameters ---------------------------------------------------------------------
 * One field per parameter of the slave's Variable table (_PARAMETERS), named as the
 * variable, with the same meaning, units and start values (ctl_params_default). The text
 * parameters keep the slave's syntax:
 *   law                "ft", "emod", "sigma", "gradient" or "frozen"
 *   fls_inputs         comma-separated names from x1, x2, x2dot, S, Sdot ("x1,x2,x2dot")
 *   fls_centres        one comma-separated list for every input ("-4,-3,3,4"), or one list
 *                      per input separated by semicolons ("-1,1;-2,0,2")
 *   fls_input_scaling  comma-separated factor per input, or one value for all ("1,1,1")
 *   filter_hold        "foh" or "zoh"
 *   integrator         "ab2" or "euler"
 * Numbers in the lists are read as Python's float() reads them (decimal, inf, nan). */
typedef struct CtlParams {
    double K;                    /**< gain of S = K e1 + de1/dt (13) [1/s], > 0 */
    double Lambda;               /**< gain of r = dS/dt + Lambda S + e_u (15) [1/s], > 0 */
    double k_s;                  /**< feedback gain of (24) [1/s], > 0 */
    double kappa;                /**< time constant of the filters (26) [s], > 0 */
    double ell;                  /**< forgetting rate of H and G (28) [1/s], > 0 */
    double Gamma;                /**< adaptation gain of (31) [1/s^2], >= 0 */
    double L;                    /**< finite-time leakage gain of (32) [-], >= 0 */
    double m_s_nominal;          /**< nominal sprung mass in (14), (24) [kg], > 0 */
    double tau_nominal;          /**< nominal input delay of (14) [s], >= 0 */
    int coupling_delay_steps;    /**< steps added to tau_nominal in (14), >= 0 */
    char law[CTL_TEXT_SIZE];     /**< adaptive law */
    int delay_compensation;      /**< 0: e_u = 0 in (15); otherwise (14) */
    double nu;                   /**< e-modification gain [s^3/m], >= 0 */
    double sigma_m;              /**< sigma-modification gain [s], >= 0 */
    char fls_inputs[CTL_TEXT_SIZE];
    char fls_centres[CTL_TEXT_SIZE];
    double fls_width;            /**< Gaussian width sigma of (7), > 0 */
    char fls_input_scaling[CTL_TEXT_SIZE];
    double W_hat_initial;        /**< initial weight of every rule [m/s^3], finite,
                                      sqrt(n_rules) |W_hat_initial| <= W_max */
    double W_max;                /**< projection radius [m/s^3], > 0, inf = off */
    double O_epsilon;            /**< guard of O/|O| in (32) [m/s^2], > 0 */
    double U_max;                /**< force limit with anti-windup of (23) [N], >= 0,
                                      0 (or inf) = off */
    double pe_check_interval;    /**< interval between lambda_min(H) evaluations [s], > 0 */
    char filter_hold[CTL_TEXT_SIZE];
    char integrator[CTL_TEXT_SIZE];
} CtlParams;

/** Types of the parameters, as in the Variable table. */
typedef enum { CTL_REAL, CTL_INTEGER, CTL_BOOLEAN, CTL_STRING } CtlParamType;

/** One field of CtlParams: its Variable-table name and type, and where it is. A REAL is a
 *  double, an INTEGER or BOOLEAN an int (0/1), a STRING a char[CTL_TEXT_SIZE] (set it
 *  with ctl_params_set_text). */
typedef struct CtlParamField {
    const char *name;
    CtlParamType type;
    size_t offset; /* offsetof(CtlParams, name) */
} CtlParamField;

/** Number of parameters (fields of CtlParams). */
#define CTL_N_PARAMS 25

/** Field i of CtlParams in the order of the Variable table's parameters; NULL for
 *  i >= CTL_N_PARAMS. For glue that maps variables to fields by name or index. */
CTL_API const CtlParamField *ctl_param_field(size_t i);

/** Report function: called once per problem with one full sentence. */
typedef void (*CtlReport)(void *ctx, const char *message);
/** calloc-style allocation (zeroed memory), the shape of fmi2CallbackAllocateMemory. */
typedef void *(*CtlAlloc)(size_t n, size_t size);
/** Release of what CtlAlloc returned, the shape of fmi2CallbackFreeMemory. */
typedef void (*CtlFree)(void *p);

/** Fill *p with the start values of the Variable table (the paper's section IV). */
CTL_API void ctl_params_default(CtlParams *p);

/** Copy value into the text parameter called name ("law", "fls_inputs", "fls_centres",
 *  "fls_input_scaling", "filter_hold", "integrator"). Returns 0; -1 for an unknown name
 *  or a NULL argument (nothing changed); 1 if value is longer than CTL_TEXT_SIZE - 1
 *  characters (the buffer is then left without a NUL, which ctl_params_check reports). */
CTL_API int ctl_params_set_text(CtlParams *p, const char *name, const char *value);

/** Check every parameter with the rules of ControllerParameters.validate() and of the
 *  slave (U_max >= 0, coupling_delay_steps >= 0, list syntax). Each problem is reported
 *  as one sentence naming the parameter, its value and its allowed range (report may be
 *  NULL: then nothing is reported). Returns the number of problems (0: usable). */
CTL_API int ctl_params_check(const CtlParams *p, CtlReport report, void *ctx);

/** Number of fuzzy rules the parameters give (product of the centre counts), 0 if any
 *  parameter has a problem. */
CTL_API size_t ctl_params_n_rules(const CtlParams *p);

/* --- instance ------------------------------------------------------------------------ */
typedef struct CtlInstance CtlInstance;

/** Create an instance for the parameters (copied). NULL if they have problems (each one
 *  reported) or memory is short (reported). alloc and dealloc may be NULL (then calloc
 *  and free); they are kept and used for every later allocation and release. The step
 *  size is fixed by the first ctl_step, as the Python slave builds its core then. */
CTL_API CtlInstance *ctl_create(const CtlParams *p, CtlAlloc alloc, CtlFree dealloc,
                        CtlReport report, void *ctx);

/** Release the instance and everything it owns (NULL is allowed). */
CTL_API void ctl_free(CtlInstance *inst);

/** Back to the state right after ctl_create: no step taken, step size not yet fixed,
 *  U = 0, filters 0, H = G = 0, W_hat = W_hat_initial, outputs at their initial values. */
CTL_API void ctl_reset(CtlInstance *inst);

/** Number of rules of the instance. */
CTL_API size_t ctl_n_rules(const CtlInstance *inst);

/** Advance from t_k to t_k+1 with the measurements x1 [m], x2 [m/s], x2dot [m/s^2] at t_k
 *  held, over the step h [s]; what the slave's step does:
 *  - a non-finite x1, x2 or x2dot: CTL_DISCARD, nothing changes;
 *  - h not finite and > 0, or (after the first step) not within relative 1e-9 of the
 *    first step: CTL_ERROR, nothing changes;
 *  - the first step fixes h, the compensator delay tau_nominal + coupling_delay_steps h,
 *    the filter coefficients and the lambda_min(H) check interval;
 *  - U or |O| not finite after the step: CTL_DISCARD (divergence), outputs held;
 *  - otherwise CTL_OK, and the outputs are those of this step.
 *  ctl_message tells why a step was not CTL_OK. */
CTL_API int ctl_step(CtlInstance *inst, double x1, double x2, double x2dot, double h);

/** Why the last ctl_step or ctl_state_load was not CTL_OK: one sentence ("" if it was). */
CTL_API const char *ctl_message(const CtlInstance *inst);

/** Write the CTL_N_OUTPUTS outputs, in the order of the Variable table's outputs:
 *   [0] actuator_force       U (23) for the step that starts now [N]
 *   [1] actuator_force_rate  dU/dt (24) of the last step [N/s]
 *   [2] S                    (13) [m/s]
 *   [3] r                    (15) [m/s^2]
 *   [4] e_u                  (14) [m/s^2]
 *   [5] regression_target    V (28) [m/s^3]
 *   [6] W_norm               |W_hat| [m/s^3]
 *   [7] O_norm               |O| = |H W_hat - G| (28) [m/s^2]
 *   [8] lambda_min_H         smallest eigenvalue of H [s], refreshed every check interval
 *   [9 + i] W_hat[i + 1]     i = 0..63 (0 for i >= n_rules)
 *  Before the first step: U = 0, W_norm = |W_hat(0)|, W_hat[i] = W_hat_initial, the rest
 *  0. After a step that was not CTL_OK they are held. */
CTL_API void ctl_outputs(const CtlInstance *inst, double *out);

/** Name of output i of ctl_outputs as in the Variable table ("actuator_force", ...,
 *  "W_hat[64]"), NULL for i >= CTL_N_OUTPUTS. */
CTL_API const char *ctl_output_name(size_t i);

/** The fixed step size [s], 0 before the first step. */
CTL_API double ctl_step_size(const CtlInstance *inst);

/** Copy all n_rules weights W_hat (of the core, also after a divergent step). */
CTL_API void ctl_weights(const CtlInstance *inst, double *out);

/* --- state ----------------------------------------------------------------------------
 * The state is a byte buffer: a header (magic "FTSC", format version, total size, rule
 * count, history length), every internal quantity as native doubles and integers, the
 * outputs, and a 64-bit FNV-1a checksum of all bytes before it. Native byte order: a state
 * is meant for the same build on the same kind of machine (FMI's serialized state). */
#define CTL_STATE_VERSION 1u

/** Bytes ctl_state_save writes now (it depends on whether the step size is fixed). */
CTL_API size_t ctl_state_size(const CtlInstance *inst);

/** Write the state into buf, which has room for size bytes. Returns the bytes written,
 *  0 if size < ctl_state_size(inst). Changes nothing in the instance. */
CTL_API size_t ctl_state_save(const CtlInstance *inst, void *buf, size_t size);

/** Restore a state written by ctl_state_save of an instance with the same rule count.
 *  Returns CTL_OK, or CTL_ERROR and leaves the instance unchanged (ctl_message says why)
 *  for a buffer of the wrong size, magic, version, rule count or checksum, or if memory
 *  for another history length is short. Continuing after a load is bitwise identical to
 *  continuing the saved instance. */
CTL_API int ctl_state_load(CtlInstance *inst, const void *buf, size_t size);

#ifdef __cplusplus
}
#endif

#endif /* FTSC_CONTROLLER_H */
