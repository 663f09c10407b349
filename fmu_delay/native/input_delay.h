/*
 * input_delay.h - the InputDelay's delay line in C99, free of FMI: the C counterpart of
 * fmu_delay/compensation.py (compensated_delay) and fmu_common/delay_line.py (split_delay,
 * DelayLine.push_ramp), which are its specification: the same arithmetic in the same
 * order, so that with IEEE doubles and no fused multiply-adds the outputs are bitwise the
 * Python FMU's.
 *
 * The line delays by d = tau - c h (c = coupling_steps; refused below -1e-9 h, clamped at
 * 0), split as d / h = n + f (a whole number of steps within 1e-9). It holds the newest
 * n + 2 samples, oldest first, in a ring; push appends u_k and gives
 *   u(t_k - d) = (1 - f) u_{k-n} + f u_{k-n-1}
 * and the slope over the coming step, 0 when n = 0. It is built at the first step, when h
 * is known; before it the outputs are initial_output and 0. Only libc and libm; no global
 * state.
 */
#ifndef FTSC_INPUT_DELAY_H
#define FTSC_INPUT_DELAY_H

#include <stddef.h>

/* The longest line (samples) the core allocates; a longer one is refused. */
#define ID_MAX_SAMPLES 100000000UL

typedef struct {
    double delay;          /* tau [s], finite and >= 0 */
    int coupling_steps;    /* c >= 0 */
    double initial_output; /* history before the start, finite */
} IdParams;

typedef struct {
    IdParams p;
    int built;        /* 0 until the first step */
    double h;         /* the step of the line */
    long whole_steps; /* n */
    double fraction;  /* f */
    size_t size;      /* n + 2 */
    size_t head;      /* ring index of the oldest sample */
    double *samples;  /* size samples, or NULL */
    double u;         /* the input of the coming step */
    double u_delayed, u_delayed_rate; /* the outputs */
} InputDelayCore;

typedef void (*IdReport)(void *ctx, const char *message);

/* Every problem of p as one sentence (InputDelay._check); returns their number. */
int id_params_check(const IdParams *p, IdReport report, void *ctx);

/* Start from p (checked): no line yet, outputs initial_output and 0. */
void id_init(InputDelayCore *c, const IdParams *p);

/* Release the line. */
void id_free(InputDelayCore *c);

/* One step of h with the input c->u: builds the line at the first step (0, or -1 reported
 * and nothing changed for a delay shorter than the coupling or a line too long), then
 * pushes the input and sets the outputs. */
int id_step(InputDelayCore *c, double h, IdReport report, void *ctx);

/* The state: [built, h, samples oldest first] as doubles; its size in bytes now. */
size_t id_state_size(const InputDelayCore *c);
void id_state_save(const InputDelayCore *c, double *out);
/* 0, or -1 reported and nothing changed for bytes that do not fit these parameters. */
int id_state_load(InputDelayCore *c, const void *buf, size_t size, IdReport report, void *ctx);

#endif /* FTSC_INPUT_DELAY_H */
