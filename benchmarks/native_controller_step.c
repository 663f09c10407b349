/*
 * native_controller_step.c - time the C controller core's step (fmu_controller/native),
 * 64 rules (the paper's FLS), no FMI and no Python in the process.
 *
 * Build and run (or: python benchmarks/native_controller_step.py):
 *   cc -std=c99 -Wall -Wextra -Werror -pedantic -O2 -Ifmu_controller/native \
 *      benchmarks/native_controller_step.c fmu_controller/native/[a-z]*.c -lm -o step_bench
 *   ./step_bench [steps]
 *
 * Prints the mean time per ctl_step over `steps` steps of 1 ms (default 200000) after a
 * warm-up, three ways: the default parameters (lambda_min(H) every 0.1 s, i.e. every
 * 100th step, included in the mean), the same without the PE check (interval 1e9 s), and
 * one lambda_min(H) evaluation alone. Each figure is the best of five repetitions. It
 * also saves, loads and frees instances, so a sanitizer build with leak detection checks
 * that the core releases what it takes.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "controller.h"

#define REPETITIONS 5
static const double STEP = 1e-3;

/* CPU time of this thread: on a shared machine it leaves out the time the thread waits
 * for a core (wall-clock time would count it). */
static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void print_problem(void *ctx, const char *message)
{
    (void)ctx;
    fprintf(stderr, "%s\n", message);
}

/* A road-like motion of the body and its derivatives at step k. */
static void sensors(long k, double *x)
{
    const double t = (double)k * STEP, w1 = 2 * 3.14159265358979 * 1.3,
                 w2 = 2 * 3.14159265358979 * 9.7;
    x[0] = 0.04 * sin(w1 * t) + 0.002 * sin(w2 * t);
    x[1] = 0.04 * w1 * cos(w1 * t) + 0.002 * w2 * cos(w2 * t);
    x[2] = -0.04 * w1 * w1 * sin(w1 * t) - 0.002 * w2 * w2 * sin(w2 * t);
}

/* Best mean seconds per step over REPETITIONS runs of `steps` steps. */
static double time_steps(CtlInstance *inst, long steps, long *k, double *checksum)
{
    double best = HUGE_VAL, x[3], out[CTL_N_OUTPUTS];
    int r;
    for (r = 0; r < REPETITIONS; ++r) {
        long i;
        const double start = now();
        double elapsed;
        for (i = 0; i < steps; ++i, ++*k) {
            sensors(*k, x);
            if (ctl_step(inst, x[0], x[1], x[2], STEP) != CTL_OK) {
                fprintf(stderr, "step %ld: %s\n", *k, ctl_message(inst));
                exit(1);
            }
        }
        elapsed = (now() - start) / (double)steps;
        if (elapsed < best)
            best = elapsed;
        ctl_outputs(inst, out);
        *checksum += out[0];
    }
    return best;
}

static CtlInstance *create(double pe_check_interval)
{
    CtlParams p;
    CtlInstance *inst;
    ctl_params_default(&p);
    p.pe_check_interval = pe_check_interval;
    inst = ctl_create(&p, NULL, NULL, print_problem, NULL);
    if (inst == NULL)
        exit(1);
    return inst;
}

int main(int argc, char **argv)
{
    const long steps = argc > 1 ? atol(argv[1]) : 200000;
    const long warm_up = steps / 10 > 1000 ? steps / 10 : 1000;
    CtlInstance *with_pe = create(0.1), *without_pe = create(1e9), *copy = create(0.1);
    long k1 = 0, k2 = 0;
    double checksum = 0.0, mean_pe, mean_plain, eig_best = HUGE_VAL, x[3];
    size_t size;
    unsigned char *state;
    int r;
    if (steps < 1)
        return 1;
    time_steps(with_pe, warm_up, &k1, &checksum);
    time_steps(without_pe, warm_up, &k2, &checksum);
    mean_pe = time_steps(with_pe, steps, &k1, &checksum);
    mean_plain = time_steps(without_pe, steps, &k2, &checksum);
    /* one PE check alone: a fresh check interval of one step, minus a plain step */
    size = ctl_state_size(with_pe);
    state = (unsigned char *)malloc(size);
    if (state == NULL || ctl_state_save(with_pe, state, size) != size
        || ctl_state_load(copy, state, size) != CTL_OK)
        return 1;
    {
        CtlInstance *every = create(STEP); /* lambda_min(H) at every step */
        long k3 = 0, i;
        time_steps(every, warm_up, &k3, &checksum);
        for (r = 0; r < REPETITIONS; ++r) {
            const double start = now();
            for (i = 0; i < 2000; ++i, ++k3) {
                sensors(k3, x);
                ctl_step(every, x[0], x[1], x[2], STEP);
            }
            if ((now() - start) / 2000.0 < eig_best)
                eig_best = (now() - start) / 2000.0;
        }
        ctl_free(every);
    }
    printf("C controller step, %lu rules, h = 1 ms, best of %d runs of %ld steps:\n",
           (unsigned long)ctl_n_rules(with_pe), REPETITIONS, steps);
    printf("  %.3f us/step with lambda_min(H) every 0.1 s (the default)\n", 1e6 * mean_pe);
    printf("  %.3f us/step without the PE check\n", 1e6 * mean_plain);
    printf("  %.1f us for one lambda_min(H) of the 64 x 64 H (step with it minus without)\n",
           1e6 * (eig_best - mean_plain));
    printf("  (checksum %g)\n", checksum);
    free(state);
    ctl_free(with_pe);
    ctl_free(without_pe);
    ctl_free(copy);
    return 0;
}
