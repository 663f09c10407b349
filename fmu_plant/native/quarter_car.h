/*
 * quarter_car.h - the quarter car of the paper in C99, free of FMI: the C counterpart of
 * fmu_plant/quarter_car.py, which is its specification (the same equations, in the same
 * order of operations, so that with IEEE double arithmetic and no contraction into fused
 * multiply-adds, as -std=c99 gives, the results are the Python core's).
 *
 * State x = [x1, x2, x3, x4] = [z_s, dz_s/dt, z_u, dz_u/dt] (2); dynamics (3) with the
 * forces of (56):
 *   dx1/dt = x2
 *   dx2/dt = (U - F_d - F_s) / m_s
 *   dx3/dt = x4
 *   dx4/dt = (F_d + F_s - F_t - F_b - U) / m_u
 *   F_d = b_s (x2 - x4),  F_s = k_s (x1 - x3) + k_sn (x1 - x3)^3,
 *   F_t = k_t (x3 - z_r), F_b = b_t (x4 - dz_r/dt)
 * Over a communication step [t_k, t_k + h) the force and the road are straight lines:
 *   U(t) = U_k + dU_k (t - t_k),  z_r(t) = z_k + v_k (t - t_k),  dz_r/dt = v_k.
 * Classical RK4 with n = ceil(h / max_internal_step) equal sub-steps (the Python core
 * subtracts 1e-9 before the ceiling, and so does this one). Only libc; no global state.
 */
#ifndef FTSC_QUARTER_CAR_H
#define FTSC_QUARTER_CAR_H

#include <stddef.h>

/* Standard gravity [m/s^2] (the Python core's STANDARD_GRAVITY). */
#define QC_STANDARD_GRAVITY 9.80665
/* Outputs of qc_outputs, in the order of the Python core's OUTPUT_NAMES. */
#define QC_N_OUTPUTS 8
/* Bytes of the state qc_state_save writes: the four states and the four inputs. */
#define QC_STATE_SIZE (8 * sizeof(double))

/* Physical constants and initial condition, as QuarterCarParameters (same names, units). */
typedef struct {
    double m_s;               /* sprung mass [kg], > 0 */
    double m_u;               /* unsprung mass [kg], > 0 */
    double b_s;               /* suspension damping [N.s/m], >= 0 */
    double k_s;               /* linear spring stiffness [N/m], > 0 */
    double k_sn;              /* cubic spring coefficient [N/m^3], >= 0 */
    double k_t;               /* tire stiffness [N/m], > 0 */
    double b_t;               /* tire damping [N.s/m], >= 0 */
    double x1_0, x2_0, x3_0, x4_0; /* initial state [m, m/s, m, m/s] */
    double max_internal_step; /* largest RK4 sub-step [s], > 0 */
    double gravity;           /* gravity for the static tire load of (5) [m/s^2], > 0 */
} QcParams;

typedef struct {
    QcParams p;
    double inv_ms, inv_mu, static_load; /* precomputed as the Python core does */
    double x1, x2, x3, x4;              /* the state */
    double force, force_rate, road_height, road_velocity; /* the inputs of the step */
} QuarterCar;

/* Report function: one sentence per problem. */
typedef void (*QcReport)(void *ctx, const char *message);

/* Every problem of p reported as a sentence (QuarterCarParameters.validate()); returns
 * their number. report may be NULL. */
int qc_params_check(const QcParams *p, QcReport report, void *ctx);

/* Start from p (checked): initial state, zero inputs. */
void qc_init(QuarterCar *q, const QcParams *p);

/* Integrate over one communication step of h [s] (QuarterCar.advance): 0, or -1 with the
 * car unchanged if the state would not be finite or h needs more than 1e8 sub-steps. */
int qc_advance(QuarterCar *q, double h);

/* The measured quantities now (QuarterCar.output_values): body displacement, velocity and
 * acceleration, wheel displacement and velocity, stroke, tire force, tire-load ratio. */
void qc_outputs(const QuarterCar *q, double out[QC_N_OUTPUTS]);

/* The state as QC_STATE_SIZE bytes, and back. */
void qc_state_save(const QuarterCar *q, void *buf);
void qc_state_load(QuarterCar *q, const void *buf);

#endif /* FTSC_QUARTER_CAR_H */
