/*
 * block_loop.c - the loop of the master (cosim.engine.wired_master.run_wired: one plant
 * and N controllers through a wiring table, the quarter car its N = 1 case) in C, for
 * FMUs that are not pythonfmu FMUs.
 *
 * It does, step for step and in the same order, what the Python loop does: record the
 * commands, check divergence, push each command into its delay line (a ring of the same
 * n + 2 samples as fmu_common.delay_line.DelayLine, with the same arithmetic), set the
 * plant's and the controllers' inputs from the block, step them, read the next commands
 * and the next plant outputs. Built with -std=c99 -ffp-contract=off, so every sum and
 * product rounds as Python's floats do: the results are the Python loop's, bit for bit.
 * It calls the FMUs' functions through the pointers the caller gives; no global state.
 * Each FMU is FMI 2.0 (fmi2SetReal, fmi2GetReal, fmi2DoStep) or FMI 3.0 (fmi3SetFloat64,
 * fmi3GetFloat64, fmi3DoStep, whose value references may be arrays of several values); the
 * port has the one set of pointers and NULL for the other.
 */

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

typedef int (*SetReal)(void *, const unsigned int *, size_t, const double *);
typedef int (*GetReal)(void *, const unsigned int *, size_t, double *);
typedef int (*DoStep)(void *, double, double, int);
typedef int (*SetFloat64)(void *, const unsigned int *, size_t, const double *, size_t);
typedef int (*GetFloat64)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*DoStep3)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* One FMU's functions and value references (cosim.engine.fmu_instance.RealPort). */
typedef struct {
    void *component;
    SetReal set_real;       /* FMI 2.0, or NULL */
    GetReal get_real;
    DoStep do_step;
    SetFloat64 set_float64; /* FMI 3.0, or NULL */
    GetFloat64 get_float64;
    DoStep3 do_step3;
    const unsigned int *vr_in, *vr_out;
    size_t n_in, n_out;     /* value references */
    size_t nv_in, nv_out;   /* values (FMI 2.0: as many as value references) */
} Port;

/* A delay line (fmu_common.delay_line.DelayLine): samples[(head + i) % size] is its
 * position i, oldest first; ramps is DelayBuffer.force_ramps. */
typedef struct {
    double *samples;
    long size, head, whole_steps;
    double fraction, delay_h;
    int ramps;
} Line;

/* What stopped cosim_step_wired (besides reaching its last row). */
enum { RAN = 0, DONE = 1, DIVERGED = 2, ROAD = 3, FAILED = 4 };
/* Which call failed. */
enum { P_SET = 0, C_SET = 1, P_STEP = 2, C_STEP = 3, C_GET = 4, P_GET = 5 };
/* The "status" of an fmi3DoStep that set terminateSimulation (cosim.engine.fmi3_slave). */
enum { TERMINATED = 6 };

static int set_inputs(const Port *p, const double *values) {
    return p->set_real ? p->set_real(p->component, p->vr_in, p->n_in, values)
                       : p->set_float64(p->component, p->vr_in, p->n_in, values, p->nv_in);
}

static int get_outputs(const Port *p, double *values) {
    return p->get_real ? p->get_real(p->component, p->vr_out, p->n_out, values)
                       : p->get_float64(p->component, p->vr_out, p->n_out, values, p->nv_out);
}

/* doStep with noSetFMUStatePriorToCurrentPoint; FMI 3.0's flags read: no event mode and no
 * early return were asked for, a request to terminate ends the run. */
static int step(const Port *p, double t, double h) {
    bool event = false, terminate = false, early = false;
    double last = t;
    int s;
    if (p->do_step) return p->do_step(p->component, t, h, 1);
    s = p->do_step3(p->component, t, h, true, &event, &terminate, &early, &last);
    return s <= 1 && terminate ? TERMINATED : s;
}

/* Position i (0 <= i, head < size) of the ring; a subtraction, not a division. */
static double at(const Line *l, long i) {
    long j = l->head + i;
    while (j >= l->size) j -= l->size;
    return l->samples[j];
}

/* DelayLine.push_ramp (ramps) or DelayBuffer.push_force (held), after appending u. */
static void push(Line *l, double u, double *delayed, double *rate) {
    const double f = l->fraction;
    double a;
    l->samples[l->head] = u;
    l->head = l->head + 1 == l->size ? 0 : l->head + 1;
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
 * The loop of cosim.engine.wired_master (one plant, N controllers through a wiring table)
 * in C: cosim_step_wired does, row for row and call for call, what the Python loop
 * (cosim.engine.wired_python.PythonRows) does, on the same block (a row is the result's
 * row, laid out by cosim.engine.wired_layout.WiredLayout) and with the same arithmetic, so
 * its rows are that loop's bit for bit. The quarter car through run_wired is its N = 1
 * case.
 */

/* One row of the wiring table while the run goes. */
typedef struct {
    Port port;               /* component NULL: no FMU (open loop or passive) */
    Line line;               /* its own delay line */
    long force_col;          /* actuator_force_delayed; its rate + 1, the command + 2 */
    long diag_col;           /* its first diagnostic */
    const long *sensor_cols; /* the columns of its inputs, in the port's order */
    long n_sensors;
    double *sensors;         /* n_sensors values set at each step */
    double *got;             /* the force and the diagnostics got at each step */
    long n_got;
    const double *commands;  /* no FMU: U at every point 0 .. n_steps */
    double command;          /* U at the current point */
} WiredCtrl;

/* The plant, the roads and the controllers of one wired run. */
typedef struct {
    Port plant;
    double t0, h, limit;
    long n_steps, width, plant_col, n_plant_out;
    const long *guarded;     /* the columns the divergence guard watches */
    long n_guarded;
    const long *plant_in_cols; /* the columns of the plant's inputs, in the port's order */
    double *plant_in;
    const long *road_col;    /* each road's height column; its slope is the next */
    const double *const *heights; /* each road's heights at the points k_road .. */
    long n_roads, k_road;
    WiredCtrl *ctrls;
    long n_ctrls;
    long who;                /* FAILED: -1 the plant, else the controller's index */
    int call, status;        /* FAILED: which call (P_SET ...) and its status */
} Wired;

/* The event of cosim_step_wired when a plant output or a command is not finite. */
enum { NON_FINITE = 5 };

static long failed(Wired *w, long who, int call, int status) {
    w->who = who;
    w->call = call;
    w->status = status;
    return FAILED;
}

/* Whether the plant outputs `out` and every controller's command are finite. */
static bool all_finite(const Wired *w, const double *out) {
    long n;
    for (n = 0; n < w->n_plant_out; ++n)
        if (!isfinite(out[n])) return false;
    for (n = 0; n < w->n_ctrls; ++n)
        if (!isfinite(w->ctrls[n].command)) return false;
    return true;
}

/* One row, i of the block `cell` (point k): the event it ends with. */
static long wired_row(Wired *w, double *cell, long i, long k) {
    const double h = w->h, t = w->t0 + (double)k * h;
    double *row = cell + i * w->width, *next = row + w->width;
    const long j = k - w->k_road;
    long r, c, n;
    int s;
    row[0] = t;
    for (r = 0; r < w->n_roads; ++r) {
        const double *z = w->heights[r];
        row[w->road_col[r]] = z[j];
        row[w->road_col[r] + 1] = k < w->n_steps ? (z[j + 1] - z[j]) / h : 0.0;
    }
    for (c = 0; c < w->n_ctrls; ++c) row[w->ctrls[c].force_col + 2] = w->ctrls[c].command;
    for (n = 0; n < w->n_guarded; ++n)
        if (!(fabs(row[w->guarded[n]]) <= w->limit)) return DIVERGED;
    for (c = 0; c < w->n_ctrls; ++c) {
        WiredCtrl *q = &w->ctrls[c];
        push(&q->line, q->command, &row[q->force_col], &row[q->force_col + 1]);
    }
    if (k == w->n_steps) return DONE;
    for (r = 0; r < w->n_roads; ++r)
        if (!isfinite(row[w->road_col[r] + 1])) return ROAD;
    for (n = 0; n < 2 * (w->n_roads + w->n_ctrls); ++n) w->plant_in[n] = row[w->plant_in_cols[n]];
    if ((s = set_inputs(&w->plant, w->plant_in)) > 1) return failed(w, -1, P_SET, s);
    for (c = 0; c < w->n_ctrls; ++c) {
        WiredCtrl *q = &w->ctrls[c];
        if (!q->port.component) continue;
        for (n = 0; n < q->n_sensors; ++n) q->sensors[n] = row[q->sensor_cols[n]];
        if ((s = set_inputs(&q->port, q->sensors)) > 1) return failed(w, c, C_SET, s);
    }
    if ((s = step(&w->plant, t, h)) > 1) return failed(w, -1, P_STEP, s);
    for (c = 0; c < w->n_ctrls; ++c) {
        WiredCtrl *q = &w->ctrls[c];
        if (!q->port.component) {
            q->command = q->commands[k + 1];
            continue;
        }
        if ((s = step(&q->port, t, h)) > 1) return failed(w, c, C_STEP, s);
        if ((s = get_outputs(&q->port, q->got)) > 1) return failed(w, c, C_GET, s);
        q->command = q->got[0];
        for (n = 1; n < q->n_got; ++n) row[q->diag_col + n - 1] = q->got[n];
    }
    if ((s = get_outputs(&w->plant, next + w->plant_col)) > 1) return failed(w, -1, P_GET, s);
    if (!all_finite(w, next + w->plant_col)) {
        next[0] = t + h;
        for (c = 0; c < w->n_ctrls; ++c) next[w->ctrls[c].force_col + 2] = w->ctrls[c].command;
        return NON_FINITE;
    }
    return RAN;
}

/*
 * Rows i0 .. i1 - 1 of the block `cell` whose row 0 is point k0 (at most to the stop
 * time). Returns the row it stopped at (i1 when `*event` is RAN), `*event` why: RAN, DONE,
 * DIVERGED, ROAD (at that row), NON_FINITE (in the outputs of that row's step, written to
 * the next row) or FAILED (w->who, w->call and w->status say which call).
 */
long cosim_step_wired(Wired *w, double *cell, long k0, long i0, long i1, long *event) {
    long i;
    for (i = i0; i < i1; ++i)
        if ((*event = wired_row(w, cell, i, k0 + i)) != RAN) return i;
    *event = RAN;
    return i1;
}
