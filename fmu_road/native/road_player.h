/*
 * road_player.h - the RoadPlayer's road in C99, free of FMI: the C counterpart of
 * fmu_road/road_profile.py (RoadPlayerParameters.validate, read_time_table, RoadProfile),
 * its specification, in the same order of operations. At t_k = t_0 + k h the outputs are
 * z_r(t_k) and (z_r(t_k+1) - z_r(t_k)) / h. Roads: 0 flat, 1 the bump
 * A/2 (1 - cos(2 pi V t / L)) on [0, L/V], 2 a CSV table 'time [s],height [m]' read from
 * the FMU's resources folder (a relative path) and interpolated as numpy.interp does.
 * Only libc and libm; no global state.
 */
#ifndef FTSC_ROAD_PLAYER_H
#define FTSC_ROAD_PLAYER_H

#include <stddef.h>

enum { RP_FLAT = 0, RP_BUMP = 1, RP_TABLE = 2, RP_N_ROADS = 3 };

typedef struct {
    int road;
    double amplitude, length, speed; /* the bump: A [m], L [m], V [m/s] */
    double step_size;                /* h [s] */
    const char *table;               /* road = table: the CSV file */
} RpParams;

typedef struct {
    int road;
    double amplitude, length, speed, step_size, start_time;
    double *t, *z; /* the table's samples, or NULL */
    size_t n;
    double k;      /* the step counter (a whole number) */
    double height, velocity; /* the outputs */
} RoadPlayerCore;

typedef void (*RpReport)(void *ctx, const char *message);

/* Every problem of p as one sentence (validate); returns their number. */
int rp_params_check(const RpParams *p, RpReport report, void *ctx);

/* Start from p (checked) at t0, the table read relative to resources (NULL: as it is): 0,
 * or -1 reported (a table that cannot be read or is not a table). */
int rp_init(RoadPlayerCore *c, const RpParams *p, double t0, const char *resources,
            RpReport report, void *ctx);
void rp_free(RoadPlayerCore *c);

/* One step of h: the first step adopts h if it is not step_size (the Python flavour also
 * logs a warning); the outputs are those at the next communication point. */
void rp_step(RoadPlayerCore *c, double h);

/* The state: the step counter, the step and the start time, 3 doubles. */
#define RP_STATE_SIZE (3 * sizeof(double))
void rp_state_save(const RoadPlayerCore *c, double out[3]);
/* 0, or -1 (nothing changed) for a state that is not one. */
int rp_state_load(RoadPlayerCore *c, const double in[3]);

#endif /* FTSC_ROAD_PLAYER_H */
