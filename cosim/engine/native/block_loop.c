/*
 * block_loop.c - the hot loop of cosim.engine.loop.Loop.step_block in C, for two FMUs
 * that are not pythonfmu FMUs (the native plant and controller).
 *
 * It does, step for step and in the same order, what the Python loop does: record the
 * command, check divergence, push the command into the delay line (a ring of the same
 * n + 2 samples as fmu_common.delay_line.DelayLine, with the same arithmetic), set the
 * plant's and the controller's inputs from the block, step both, read the next command
 * and the next plant outputs. Built with -std=c99 -ffp-contract=off, so every sum and
 * product rounds as Python's floats do: the results are the Python loop's, bit for bit.
 * It calls the FMUs' functions through the pointers the caller gives; no global state.
 */
#include <math.h>
#include <stddef.h>

typedef int (*SetReal)(void *, const unsigned int *, size_t, const double *);
typedef int (*GetReal)(void *, const unsigned int *, size_t, double *);
typedef int (*DoStep)(void *, double, double, int);

/* One FMU's functions and value references (cosim.engine.fmu_instance.RealPort). */
typedef struct {
    void *component;
    SetReal set_real;
    GetReal get_real;
    DoStep do_step;
    const unsigned int *vr_in, *vr_out;
    size_t n_in, n_out;
} Port;

/* What the loop keeps across calls; the layout of a block row (cosim.engine.loop). */
typedef struct {
    Port plant, ctrl;
    double t0, h, limit;
    long n_steps, road_stop, width;
    long x1, stroke, road, delayed, rate, force, next, plant_col;
    /* the delay line: samples[(head + i) % size] is its position i, oldest first */
    double *samples;
    long size, head, whole_steps;
    double fraction, delay_h;
    int ramps;
} Loop;

/* What stopped cosim_step_rows (besides reaching its last row). */
enum { RAN = 0, DONE = 1, DIVERGED = 2, ROAD = 3, FAILED = 4 };
/* Which call failed. */
enum { P_SET = 0, C_SET = 1, P_STEP = 2, C_STEP = 3, C_GET = 4, P_GET = 5 };

static double at(const Loop *l, long i) { return l->samples[(l->head + i) % l->size]; }

/* DelayLine.push_ramp (ramps) or DelayBuffer.push_force (held), after appending u. */
static void push(Loop *l, double u, double *delayed, double *rate) {
    const double f = l->fraction;
    double a;
    l->samples[l->head] = u;
    l->head = (l->head + 1) % l->size;
    a = at(l, 1);
    if (!l->ramps) {
        *delayed = f == 0.0 ? a : (1.0 - f) * a + f * at(l, 0);
        *rate = 0.0;
        return;
    }
    if (f == 0.0) {
        *delayed = a;
        *rate = l->whole_steps ? (at(l, 2) - a) / l->delay_h : 0.0;
        return;
    }
    *delayed = (1.0 - f) * a + f * at(l, 0);
    *rate = l->whole_steps ? ((1.0 - f) * at(l, 2) + f * a - *delayed) / l->delay_h : 0.0;
}

/*
 * Rows i0 .. i1 - 1 of the block `cell` whose row 0 is point k0. `*command` is U at
 * row i0 on entry and at the row reached on return. Returns the rows finished; `*event`
 * says why it returned (RAN, DONE, DIVERGED, ROAD, or FAILED + 8 * call + 64 * status).
 */
long cosim_step_rows(Loop *l, double *cell, long k0, long i0, long i1, double *command,
                     long *event) {
    const double h = l->h;
    double u = *command;
    long i;
    int s;
    *event = RAN;
    for (i = i0; i < i1; ++i) {
        const long k = k0 + i;
        const double t = l->t0 + (double)k * h;
        double *row = cell + i * l->width;
        row[l->force] = u;
        if (!(fabs(row[l->x1]) <= l->limit && fabs(row[l->stroke]) <= l->limit)) {
            *event = DIVERGED;
            break;
        }
        push(l, u, &row[l->delayed], &row[l->rate]);
        if (k == l->n_steps) {
            *event = DONE;
            break;
        }
        if (k == l->road_stop) {
            *event = ROAD;
            break;
        }
        if ((s = l->plant.set_real(l->plant.component, l->plant.vr_in, l->plant.n_in,
                                   row + l->road)) > 1) {
            *event = FAILED + 8 * P_SET + 64 * s;
            break;
        }
        if ((s = l->ctrl.set_real(l->ctrl.component, l->ctrl.vr_in, l->ctrl.n_in,
                                  row + l->plant_col)) > 1) {
            *event = FAILED + 8 * C_SET + 64 * s;
            break;
        }
        if ((s = l->plant.do_step(l->plant.component, t, h, 1)) > 1) {
            *event = FAILED + 8 * P_STEP + 64 * s;
            break;
        }
        if ((s = l->ctrl.do_step(l->ctrl.component, t, h, 1)) > 1) {
            *event = FAILED + 8 * C_STEP + 64 * s;
            break;
        }
        if ((s = l->ctrl.get_real(l->ctrl.component, l->ctrl.vr_out, l->ctrl.n_out,
                                  row + l->next)) > 1) {
            *event = FAILED + 8 * C_GET + 64 * s;
            break;
        }
        u = row[l->next];
        if ((s = l->plant.get_real(l->plant.component, l->plant.vr_out, l->plant.n_out,
                                   row + l->width + l->plant_col)) > 1) {
            *event = FAILED + 8 * P_GET + 64 * s;
            break;
        }
    }
    *command = u;
    return *event == RAN ? i : i + 1;
}
