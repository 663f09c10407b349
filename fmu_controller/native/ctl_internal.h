/*
 * ctl_internal.h - what the files of the controller core share: the parsed parameters,
 * the fuzzy basis, the estimator and the instance struct. Not part of the API
 * (controller.h is); the FMI glue needs none of it.
 */
#ifndef FTSC_CTL_INTERNAL_H
#define FTSC_CTL_INTERNAL_H

#include "controller.h"

/* The functions shared between the files of the core are not exported from a shared
 * library built of it (GCC, Clang on ELF and Mach-O). */
#if defined(__GNUC__) && !defined(_WIN32)
#define CTL_INTERNAL __attribute__((visibility("hidden")))
#else
#define CTL_INTERNAL
#endif

/* Adaptive laws (parameters.py ADAPTIVE_LAWS). */
enum { CTL_LAW_FT, CTL_LAW_EMOD, CTL_LAW_SIGMA, CTL_LAW_GRADIENT, CTL_LAW_FROZEN };

/* FLS input signals, in the order of parameters.py FLS_INPUT_SIGNALS. */
enum { CTL_SIG_X1, CTL_SIG_X2, CTL_SIG_X2DOT, CTL_SIG_S, CTL_SIG_SDOT, CTL_N_SIGNALS };

/** Alignment [bytes] of the arrays and of the rows of B: an AVX2 vector of four doubles,
 *  so that no vector load of the kernels straddles two cache lines. */
#define CTL_ALIGNMENT 32u

/** n rounded up to a multiple of four doubles: arrays and rows of B that start at such
 *  offsets from a CTL_ALIGNMENT aligned block are CTL_ALIGNMENT aligned. */
#define CTL_PADDED(n) (((n) + 3u) & ~(size_t)3u)

/** Tells the compiler that p is CTL_ALIGNMENT aligned (GCC, Clang), so that vectorised
 *  loops may use aligned memory operands; nothing for other compilers. */
#if defined(__GNUC__)
#define CTL_ALIGNED(p) __builtin_assume_aligned((p), CTL_ALIGNMENT)
#else
#define CTL_ALIGNED(p) (p)
#endif

/** Length of a message buffer: room for a sentence quoting a full text parameter. */
#define CTL_MESSAGE_SIZE (2 * CTL_TEXT_SIZE + 256)

/** The parameters parsed from the text fields (valid only when the check found none). */
typedef struct CtlConfig {
    int law;
    int filter_zoh;           /* filter_hold == "zoh" */
    int ab2;                  /* integrator == "ab2" */
    size_t n_inputs;
    int signal[CTL_MAX_INPUTS];          /* CTL_SIG_* of each FLS input */
    size_t n_centres[CTL_MAX_INPUTS];
    double centres[CTL_MAX_CENTRES];     /* input 0's centres, then input 1's, ... */
    double scaling[CTL_MAX_INPUTS];
    size_t n_rules;
} CtlConfig;

/** Problems found so far, and where they go. */
typedef struct CtlProblems {
    CtlReport report;
    void *ctx;
    int count;
} CtlProblems;

/** Count one problem and report it: one sentence, printf-formatted (parameters.c). */
CTL_INTERNAL void ctl_problem(CtlProblems *pr, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/** The list parameters (parameter_lists.c): each fills its part of cfg and reports its
 *  problems. Inputs: returns their number; centres: the number of centre sets, *ok = 0 on
 *  a problem; scaling: 1 if usable. */
CTL_INTERNAL size_t ctl_parse_inputs(CtlProblems *pr, const char *text, CtlConfig *cfg);
CTL_INTERNAL size_t ctl_parse_centres(CtlProblems *pr, const char *text, size_t n_inputs,
                                      CtlConfig *cfg, int *ok);
CTL_INTERNAL int ctl_parse_scaling(CtlProblems *pr, const char *text, size_t n_inputs,
                                   CtlConfig *cfg);

/** Check p, reporting each problem; if cfg is not NULL and there is none, fill it.
 *  Returns the number of problems (parameters.c). */
CTL_INTERNAL int ctl_check_parse(const CtlParams *p, CtlConfig *cfg, CtlReport report,
                                 void *ctx);

/** Shortest "%.*g" text of v that reads back as v, as Python's repr (parameters.c). */
CTL_INTERNAL void ctl_format_double(char *out, size_t size, double v);

/* --- filters.c ------------------------------------------------------------------------ */
/** x_f,k = a x_f,k-1 + b0 u_k + b1 u_k-1: exact discretisation of 1/(kappa s + 1) (26). */
CTL_INTERNAL void ctl_lowpass(double kappa, double h, int zoh, double *a, double *b0,
                              double *b1);
/** decay = exp(-ell h), weight = (1 - exp(-ell h)) / ell of the forgetting in (28). */
CTL_INTERNAL void ctl_forgetting(double ell, double h, double *decay, double *weight);
/** delay / h = whole + fraction, 0 <= fraction < 1, whole if within 1e-9 (split_delay).
 *  Returns 0, or -1 if the whole steps do not fit in a size_t. */
CTL_INTERNAL int ctl_split_delay(double delay, double h, size_t *whole,
                                 double *fraction);
/** Python's round(): to nearest, ties to even. */
CTL_INTERNAL double ctl_round_half_even(double x);

/* --- fls.c ------------------------------------------------------------------------------ */
typedef struct CtlBasis {
    size_t n_inputs, n_rules;
    int signal[CTL_MAX_INPUTS];
    double gain[CTL_MAX_INPUTS];         /* s_i / sigma */
    size_t count[CTL_MAX_INPUTS], offset[CTL_MAX_INPUTS];
    size_t n_ordered[CTL_MAX_INPUTS];
    double scaled[CTL_MAX_CENTRES];      /* c / sigma, lattice order */
    double ordered[CTL_MAX_CENTRES];     /* sorted distinct c / sigma */
    double midpoints[CTL_MAX_CENTRES];   /* between consecutive ordered centres */
    double factors[CTL_MAX_CENTRES];     /* one-dimensional factors of the last call */
} CtlBasis;

CTL_INTERNAL void ctl_basis_init(CtlBasis *basis, const CtlConfig *cfg, double width);
/** Phi (8) of the signals (x1, x2, x2dot, S, Sdot) into out[n_rules]. */
CTL_INTERNAL void ctl_basis_evaluate(CtlBasis *basis, const double *signals,
                                     double *out);

/* --- adaptation.c ------------------------------------------------------------------------ */
/** H, G, q as scale * B, B = [[B_H, B_G], [B_G^T, B_q]] of size (n+1)^2 (adaptation.py). */
typedef struct CtlEstimator {
    size_t n;
    size_t ld;            /* row stride of B: CTL_PADDED(n + 1) */
    int law, ab2;
    int avx2;             /* the kernels' AVX2 copy (kernels.c), fixed by ctl_create */
    double Gamma, L, nu, sigma_m, W_max, O_epsilon, h_Gamma, decay, weight;
    double *B;            /* (n+1) rows of stride ld, row-major; only the lower
                             triangle (j <= i) is kept, the rest is stale */
    double *z;            /* n+1 */
    double *W;            /* n+1: W_hat and the -1 of [W_hat; -1] */
    double *O_B;          /* n+1: O_B and a 0 */
    double *HO_B;         /* n */
    double *inc[2];       /* Adams-Bashforth increments, rows that take turns */
    double *increment;    /* n */
    double *work;         /* (n + 3) CTL_PADDED(n) for the eigenvalue solver */
    double scale, O_scale, O_norm, lambda_min_H, W_norm;
    unsigned long long updates;
    int O_B_ready;        /* O_B computed with this step's rank-one update */
} CtlEstimator;

/** x . y in four partial sums, vectorisable; x and y aligned (adaptation.c). */
CTL_INTERNAL double ctl_dot(const double *x, const double *y, size_t n);
/** Doubles the estimator's arrays need for n rules. */
CTL_INTERNAL size_t ctl_estimator_doubles(size_t n);
/** Point the arrays into mem (ctl_estimator_doubles(n) zeroed doubles, aligned). */
CTL_INTERNAL void ctl_estimator_bind(CtlEstimator *est, size_t n, double *mem);
CTL_INTERNAL void ctl_estimator_reset(CtlEstimator *est, double W_initial);
CTL_INTERNAL void ctl_estimator_accumulate(CtlEstimator *est, const double *Phi_f,
                                           double V);
CTL_INTERNAL void ctl_estimator_accumulate_midpoint(CtlEstimator *est,
                                                    const double *Phi_f_before,
                                                    const double *Phi_f, double V,
                                                    double V_before);
CTL_INTERNAL void ctl_estimator_update(CtlEstimator *est, const double *Phi, double r);
CTL_INTERNAL void ctl_estimator_refresh_lambda_min(CtlEstimator *est);
/** Smallest eigenvalue of the symmetric n x n matrix a (row-major, stride lda); work has
 *  (n + 3) CTL_PADDED(n) doubles, aligned; avx2 as for the kernels (eigen.c). */
CTL_INTERNAL double ctl_symmetric_lambda_min(const double *a, size_t n, size_t lda,
                                             double *work, int avx2);

/* --- kernels.c: the matrix loops (kernels_body.h), a portable and an AVX2 copy --------- */
/** 1 if this build has the AVX2 copy and this CPU and operating system can run it. */
CTL_INTERNAL int ctl_kernels_avx2(void);
/** y[0..m-1] = S x, S the symmetric m x m matrix of the lower triangle of b (stride ld). */
CTL_INTERNAL void ctl_symmetric_times(int avx2, const double *b, size_t ld, size_t m,
                                      const double *x, double *y);
/** The lower triangle of b += z z^T, and y = b x with the new b in the same pass. */
CTL_INTERNAL void ctl_rank_one_times(int avx2, double *b, size_t ld, size_t m,
                                     const double *z, const double *x, double *y);
/** Householder reduction of the lower triangle of a (destroyed) to the tridiagonal d, e
 *  (e[0] = 0); p has n doubles of room (a, p aligned, ld a multiple of 4). */
CTL_INTERNAL void ctl_tridiagonalise(int avx2, double *a, size_t n, size_t ld, double *d,
                                     double *e, double *p);
/** The elementwise loops of a step (kernels_body.h): y = (a x + b u) + c v; y = a x + b u;
 *  the Adams-Bashforth step of the increment and W += increment (row NULL: the latter
 *  alone); ctl_dot's sum. The same results in both copies. */
CTL_INTERNAL void ctl_combine3(int avx2, double *y, double a, const double *x, double b,
                               const double *u, double c, const double *v, size_t n);
CTL_INTERNAL void ctl_combine2(int avx2, double *y, double a, const double *x, double b,
                               const double *u, size_t n);
CTL_INTERNAL void ctl_add_increment(int avx2, double *W, double *increment, double *row,
                                    double a, const double *other, double b, size_t n);
CTL_INTERNAL double ctl_dot_kernel(int avx2, const double *x, const double *y, size_t n);

/* --- the instance (core.c, state.c) --------------------------------------------------- */
struct CtlInstance {
    CtlAlloc alloc;
    CtlFree dealloc;
    CtlParams params;
    CtlConfig cfg;
    CtlBasis basis;
    CtlEstimator est;
    size_t n;
    double *block;               /* what alloc returned */
    double *mem;                 /* block, aligned: the estimator's arrays, then */
    double *Phi_rows;            /* four rows of CTL_PADDED(n) for Phi and Phi_f: */
    double *Phi, *Phi_prev, *Phi_f, *Phi_f_prev;  /* the two pairs take turns */
    /* fixed by the first step */
    int configured;
    double h, a, b0, b1, b1_held;
    unsigned long long pe_check_steps;
    size_t hist_whole, hist_size, hist_head;
    double hist_fraction;
    double *hist;                /* ring of the hist_size newest U samples */
    /* the step's signals (core.py _SCALAR_STATE) */
    unsigned long long k;
    double U, r_f, Ntilde_f, S_f, Udot_f, e1, S, Sdot, e_u, U_tau, r, Ntilde, V, Udot,
        Udot_applied;
    int saturated;
    double out[CTL_N_OUTPUTS];
    char message[CTL_MESSAGE_SIZE];
};

/** Compensator delay split and history allocation for step h (core.c); 0 or -1. */
CTL_INTERNAL int ctl_configure(CtlInstance *inst, double h);

#endif /* FTSC_CTL_INTERNAL_H */
