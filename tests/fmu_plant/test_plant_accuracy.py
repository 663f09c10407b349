"""The plant FMU through the master against independent monolithic solutions.

Checklist items 20-22: accuracy against scipy ``solve_ivp`` with tight
tolerances, the order of the integrator, and physical sanity.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.engine.experiment import Experiment, ForceCommand
from cosim.engine.master import run
from cosim.roads import BumpRoad, FlatRoad, SampledRoad
from fmu_plant.quarter_car import QuarterCar, QuarterCarParameters, derivatives

pytestmark = pytest.mark.integration

TIGHT = dict(method="DOP853", rtol=1e-12, atol=1e-14)


def _bump_reference(params: QuarterCarParameters, road: BumpRoad, t: np.ndarray) -> np.ndarray:
    """x1(t) of (3) with the continuous bump road, integrated piecewise across its kinks."""
    duration = road.length / road.speed
    w = 2 * np.pi * road.speed / road.length

    def rhs(s, x):
        inside = 0.0 <= s <= duration
        z = 0.5 * road.amplitude * (1 - np.cos(w * s)) if inside else 0.0
        zdot = 0.5 * road.amplitude * w * np.sin(w * s) if inside else 0.0
        return derivatives(s, x, (0.0, z, zdot), params)

    first = solve_ivp(rhs, (0.0, duration), params.initial_state, dense_output=True, **TIGHT)
    second = solve_ivp(rhs, (duration, t[-1]), first.y[:, -1], dense_output=True, **TIGHT)
    return np.where(t <= duration, first.sol(np.minimum(t, duration))[0],
                    second.sol(np.maximum(t, duration))[0])


def test_bump_matches_monolithic_reference(plant_fmu):
    """Passive, bump road, x1(0) = 0.06 m, 1 ms step: |x1 - x1_ref| <= 1e-6 m over 5 s."""
    road = BumpRoad()
    result = run(plant_fmu, Experiment(road=road, stop_time=5.0, step=1e-3, delay=0.04))
    assert result.success, result.message
    reference = _bump_reference(QuarterCarParameters(), road, result.time)
    error = np.max(np.abs(result["body_displacement"] - reference))
    print(f"max |x1 - x1_ref| over 5 s at h = 1 ms: {error:.3e} m")
    assert error <= 1e-6
    assert result.time[-1] == 5.0


def _piecewise_linear_reference(params, t, z):
    """x1 at the grid points for exactly the road the plant integrates: the
    straight line between consecutive samples, one solve_ivp per step."""
    x = params.initial_state
    out = [x[0]]
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        v = (z[k + 1] - z[k]) / h

        def rhs(s, x, k=k, v=v):
            return derivatives(s, x, (0.0, z[k] + v * (s - t[k]), v), params)

        x = solve_ivp(rhs, (t[k], t[k + 1]), x, **TIGHT).y[:, -1]
        out.append(x[0])
    return np.array(out)


def test_halving_the_step_shrinks_the_error_at_fourth_order(plant_fmu):
    """Against the same sampled road, the RK4 error falls by ~16 per halving of h."""
    road = BumpRoad()
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        result = run(plant_fmu, Experiment(road=road, stop_time=1.0, step=h, delay=0.0),
                     plant_parameters={"max_internal_step": h})
        assert result.success, result.message
        reference = _piecewise_linear_reference(QuarterCarParameters(), result.time,
                                                road.height(result.time))
        errors.append(np.max(np.abs(result["body_displacement"] - reference)))
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    print(f"errors {[f'{e:.3e}' for e in errors]} m, ratios {[f'{r:.2f}' for r in ratios]}")
    orders = np.log2(ratios)
    np.testing.assert_allclose(orders, 4.0, atol=0.3)


def test_zero_road_and_zero_initial_condition_give_zero_motion(plant_fmu):
    result = run(plant_fmu, Experiment(road=FlatRoad(), stop_time=1.0, step=1e-3, delay=0.04),
                 plant_parameters={"x1_0": 0.0})
    assert result.success
    for name in ("body_displacement", "body_velocity", "body_acceleration",
                 "wheel_displacement", "wheel_velocity", "tire_force"):
        assert np.all(result[name] == 0.0), name


def test_constant_road_offset_and_force_reach_the_analytic_static_equilibrium(plant_fmu):
    """Road held at 5 cm and a constant 2 kN force: x3 -> z_r, and the stroke s solves
    k_s s + k_sn s^3 = U (a cubic solved here independently with numpy.roots)."""
    offset, force = 0.05, 2000.0
    road = SampledRoad([0.0, 1.0], [offset, offset], kind="time", name="offset")
    command = ForceCommand(lambda t: np.full_like(t, force), name="constant")
    result = run(plant_fmu, Experiment(road=road, stop_time=20.0, step=2e-3, delay=0.0,
                                       past_end="hold"),
                 controller=command, plant_parameters={"x1_0": 0.0})
    assert result.success
    p = QuarterCarParameters()
    roots = np.roots([p.k_sn, 0.0, p.k_s, -force])
    stroke = float(np.real(roots[np.abs(roots.imag) < 1e-9][0]))
    assert stroke == pytest.approx(force / p.k_s, rel=1e-3)  # the cubic term is small here
    np.testing.assert_allclose(result["wheel_displacement"][-1], offset, atol=1e-9)
    np.testing.assert_allclose(result["body_displacement"][-1], offset + stroke, atol=1e-9)
    np.testing.assert_allclose(result["tire_force"][-1], 0.0, atol=1e-4)


def test_energy_does_not_grow_without_control():
    """Checklist 22: with U = 0 and a flat road, the stored energy only decreases."""
    p = QuarterCarParameters()
    car = QuarterCar(p)
    energies = []
    for _ in range(3000):
        x1, x2, x3, x4 = car.state
        s = x1 - x3
        energies.append(0.5 * p.m_s * x2**2 + 0.5 * p.m_u * x4**2 + 0.5 * p.k_s * s**2
                        + 0.25 * p.k_sn * s**4 + 0.5 * p.k_t * x3**2)
        car.advance(1e-3)
    assert np.all(np.diff(energies) <= 1e-12 * energies[0])
    assert energies[-1] < 1e-3 * energies[0]


def test_advance_is_classic_rk4_over_the_right_hand_side_bitwise():
    """advance() writes the four RK4 stages out; they must be those of RK4 over _rhs, with
    the force and the road on their lines over the step, which both end at their end
    points."""
    car = QuarterCar(QuarterCarParameters(x1_0=0.06, max_internal_step=2.5e-4))
    reference = QuarterCar(QuarterCarParameters(x1_0=0.06, max_internal_step=2.5e-4))
    h, n = 1e-3, 4
    dt = h / n
    for k in range(500):
        for c in (car, reference):
            c.force, c.road_height = 800.0 * np.sin(0.02 * k), 0.03 * np.sin(0.005 * k)
            c.force_rate = 3e4 * np.cos(0.07 * k) if k % 3 else 0.0
            c.road_velocity = 0.2 * np.cos(0.03 * k)
        car.advance(h)
        x = [reference.x1, reference.x2, reference.x3, reference.x4]
        z0, v = reference.road_height, reference.road_velocity
        f0, f_rate = reference.force, reference.force_rate
        for i in range(n):
            s = i * dt
            k1 = reference._rhs(*x, z0 + v * s, f0 + f_rate * s)
            k2 = reference._rhs(*[xi + 0.5 * dt * ki for xi, ki in zip(x, k1)],
                                z0 + v * (s + 0.5 * dt), f0 + f_rate * (s + 0.5 * dt))
            k3 = reference._rhs(*[xi + 0.5 * dt * ki for xi, ki in zip(x, k2)],
                                z0 + v * (s + 0.5 * dt), f0 + f_rate * (s + 0.5 * dt))
            k4 = reference._rhs(*[xi + dt * ki for xi, ki in zip(x, k3)], z0 + v * (s + dt),
                                f0 + f_rate * (s + dt))
            x = [xi + dt / 6.0 * (a + 2.0 * (b + c) + d)
                 for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
        reference.x1, reference.x2, reference.x3, reference.x4 = x
        reference.road_height, reference.force = z0 + v * h, f0 + f_rate * h
        assert (car.x1, car.x2, car.x3, car.x4) == tuple(x), k
        assert (car.force, car.road_height) == (reference.force, reference.road_height), k
        assert car.output_values() == reference.output_values(), k
    assert abs(car.x1) > 1e-3  # it moved

