"""The predictor's state prediction is exact for the linear plant (against an integration
with scipy.linalg.expm); the numpy matrix exponential; the tire-deflection reconstruction."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from fmu_baseline import BaselineCore, BaselineParameters, StatePredictor, TireDeflection, expm
from fmu_common.delay_line import DelayLine
from fmu_plant.quarter_car import QuarterCar, QuarterCarParameters

H = 1e-3
CAR = QuarterCarParameters()


def relative_model(p: QuarterCarParameters = CAR) -> tuple[np.ndarray, np.ndarray]:
    """The quarter car of eq. (3)/(56) without the cubic term, state [x1 - x3, x2, x3 - z_r,
    x4], written out here from the equations (not taken from the code under test)."""
    ms, mu, bs, ks, kt, bt = p.m_s, p.m_u, p.b_s, p.k_s, p.k_t, p.b_t
    A = np.array([[0, 1, 0, -1],
                  [-ks / ms, -bs / ms, 0, bs / ms],
                  [0, 0, 0, 1],
                  [ks / mu, bs / mu, -kt / mu, -(bs + bt) / mu]], dtype=float)
    B = np.array([[0.0], [1 / ms], [0.0], [-1 / mu]])
    return A, B


def integrate(A, B, xi, forces, h=H):
    """The state after the held forces, one step each, by scipy.linalg.expm of the
    augmented matrix of every step."""
    n = len(A)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, B
    F = scipy.linalg.expm(M * h)
    x = np.append(xi, 0.0)
    for u in forces:
        x[n] = u
        x = F @ x
    return x[:n]


def integrate_ramps(A, B, xi, forces, h=H):
    """The state after forces that go as lines from each value to the next, one step each,
    by scipy.linalg.expm of the augmented matrix of every step (input and slope as states)."""
    n = len(A)
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n] = A, B[:, 0]
    M[n, n + 1] = 1.0
    F = scipy.linalg.expm(M * h)
    x = np.append(xi, [0.0, 0.0])
    for u0, u1 in zip(forces[:-1], forces[1:]):
        x[n], x[n + 1] = u0, (u1 - u0) / h
        x = F @ x
    return x[:n]


@pytest.mark.parametrize("seed", range(5))
def test_expm_equals_scipy(seed):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(5, 5)) * 10.0 ** rng.uniform(-3, 2)
    np.testing.assert_allclose(expm(M), scipy.linalg.expm(M), rtol=1e-12,
                               atol=1e-14 * np.abs(scipy.linalg.expm(M)).max())
    assert np.array_equal(expm(np.zeros((3, 3))), np.eye(3))


@pytest.mark.parametrize("delay", [0.04, 0.0405, 0.0, 0.0013])
def test_the_prediction_is_exact_for_the_linear_plant(delay):
    """Commands U_0 ... U_k fed through the master's delay line give the forces the plant
    receives; from the state at t_k the prediction is the state at t_(k+n+1), the instant
    the next command starts to act, whatever the command history."""
    A, B = relative_model()
    predictor = StatePredictor(A, B, delay, H)
    n = predictor.whole_steps
    assert predictor.horizon == pytest.approx((n + 1) * H)
    rng = np.random.default_rng(7)
    line = DelayLine(delay, H)
    commands = rng.normal(scale=800.0, size=120)
    commands[0] = 0.0  # U_0 = 0: the output before the first step
    applied = [line.push(u) for u in commands]  # D_j, applied over [t_j, t_j+1)
    k = 60  # the controller at t_k knows U_0 .. U_k
    for u in commands[1:k + 1]:
        predictor.push(u)
    xi_k = np.array([0.012, -0.15, 0.002, 0.4])
    # The plant's future: the forces D_k .. D_k+n, all known at t_k (delay line of U_<=k).
    future = [(1 - line.fraction) * commands[j - n] + line.fraction * commands[j - n - 1]
              for j in range(k, k + n + 1)]
    np.testing.assert_array_equal(future, applied[k:k + n + 1])
    expected = integrate(A, B, xi_k, future)
    got = predictor.predict(xi_k)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())
    assert np.abs(got - xi_k).max() > 1e-3  # the prediction does move the state


@pytest.mark.parametrize("delay", [0.04, 0.0405, 0.0013])
def test_the_prediction_is_exact_for_the_force_as_a_line_over_each_step(delay):
    """The master's linear force (tau >= h): over [t_j, t_j+1) the line from D_j to D_j+1;
    from the state at t_k the prediction is the state at t_(k+n), where the ramp towards
    the next command starts -- exact whatever the history."""
    A, B = relative_model()
    predictor = StatePredictor(A, B, delay, H, ramps=True)
    n = predictor.whole_steps
    assert predictor.ramps and predictor.horizon == pytest.approx(n * H)
    rng = np.random.default_rng(11)
    line = DelayLine(delay, H)
    commands = rng.normal(scale=800.0, size=120)
    commands[0] = 0.0
    pushed = [line.push_ramp(u) for u in commands]  # (D_j, slope over [t_j, t_j+1))
    k = 60
    for u in commands[1:k + 1]:
        predictor.push(u)
    xi_k = np.array([0.012, -0.15, 0.002, 0.4])
    ends = [d for d, _ in pushed[k:k + n + 1]]  # D_k .. D_k+n: known at t_k
    for j in range(k, k + n):  # the master's slope is the line between them
        np.testing.assert_allclose(pushed[j][1], (pushed[j + 1][0] - pushed[j][0]) / H,
                                   rtol=1e-12, atol=1e-9)
    expected = integrate_ramps(A, B, xi_k, ends)
    got = predictor.predict(xi_k)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())


def test_below_one_step_of_delay_the_force_is_held_and_so_is_the_prediction():
    A, B = relative_model()
    held, asked = StatePredictor(A, B, 0.0005, H), StatePredictor(A, B, 0.0005, H, ramps=True)
    assert not asked.ramps and asked.horizon == held.horizon
    np.testing.assert_array_equal(asked.forced, held.forced)


@pytest.mark.parametrize("ramps", [False, True])
@pytest.mark.parametrize("k_sn,bound", [(0.0, 1e-6), (1000.0, 5e-4)])
def test_the_core_predicts_the_plant_in_the_loop(k_sn, bound, ramps):
    """In a loop with the plant core (RK4) and the master's delay line, level road: the
    state the core acts on at t_k is the plant's state at t_(k+n+1) with the held force,
    at t_(k+n) with the force as a line -- to the RK4 error for the linear plant, to the
    cubic spring's size with it (k_sn s^2 / k_s = 1.4e-4 at s = 5 cm)."""
    car = QuarterCar(QuarterCarParameters(x1_0=0.05, k_sn=k_sn))
    core = BaselineCore(BaselineParameters(law="lqr", force_ramps=ramps), H)
    line = DelayLine(0.04, H)
    ahead = 40 if ramps else 41
    predicted, states, command = {}, [], 0.0
    for k in range(400):
        x1, x2, _, x3, x4, _, tire_force, _ = car.output_values()
        states.append(np.array([x1 - x3, x2, x3, x4]))  # z_r = 0
        car.force, rate = line.push_ramp(command)
        car.force_rate = rate if ramps else 0.0
        command = core.step(x1, x2, x3, x4, tire_force)
        predicted[k] = core.x_used.copy()
        car.advance(H)
    errors = [np.abs(predicted[k] - states[k + ahead]).max() / np.abs(states[k + ahead]).max()
              for k in range(50, 350)]
    assert max(errors) < bound


def test_the_tire_deflection_is_reconstructed_exactly_from_the_tire_force():
    """On the plant's piecewise-linear road the reconstruction is exact once the first
    sample's guess (road slope 0) has decayed, by b_t / (b_t + k_t h) a step."""
    car = QuarterCar(QuarterCarParameters(x1_0=0.0))
    tire = TireDeflection(CAR.k_t, CAR.b_t, H)
    t = np.arange(601) * H
    road = 0.02 * np.sin(2 * np.pi * 3.0 * t) + 0.005 * np.sin(2 * np.pi * 17.0 * t + 1.0)
    slope = np.diff(road) / H
    car.road_height, car.road_velocity = road[0], slope[0]  # as the master initialises it
    errors = []
    for k in range(600):  # outputs at t_k (after the step to t_k), then the next step
        x3, x4, tire_force = car.x3, car.x4, car.output_values()[6]
        errors.append(abs(tire.update(x3, x4, tire_force) - (x3 - road[k])))
        car.road_height, car.road_velocity = road[k], slope[k]
        car.advance(H)
    assert errors[0] > 1e-6  # the first guess is off by b_t * slope / k_t
    assert max(errors[200:]) < 1e-15
