"""The SuspensionController FMU in the closed loop (issue: controller FMU and baselines)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.controllers import make_controller
from cosim.engine.experiment import ControllerFMU, Experiment
from cosim.engine.master import run
from cosim.engine.plain_loop import run_plain
from cosim.roads import BumpRoad
from fmu_controller.parameters import ControllerParameters

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("law,compensation,interpolation,integrator", [
    ("ft", True, "linear", "ab2"), ("emod", True, "linear", "ab2"), ("ft", False, "linear", "ab2"),
    ("ft", True, "hold", "euler"), ("sigma", True, "hold", "ab2")])
def test_fmu_loop_equals_the_plain_python_loop_of_the_cores(plant_fmu, controller_fmu, law,
                                                            compensation, interpolation,
                                                            integrator):
    experiment = Experiment(road=BumpRoad(), stop_time=1.0, step=1e-3, delay=0.04)
    params = {"law": law, "delay_compensation": compensation, "tau_nominal": 0.04,
              "integrator": integrator}
    fmu = run(plant_fmu, experiment, controller=ControllerFMU(controller_fmu, params),
              force_interpolation=interpolation)
    plain = run_plain(experiment, ControllerParameters(**params),
                      force_interpolation=interpolation)
    assert fmu.success, fmu.message
    # The uncompensated loop diverges: compare up to where the master stopped it (its
    # last row holds the diverged state, without a step's inputs).
    n = len(fmu.time) - (1 if fmu.diverged else 0)
    assert n > 200
    for name in ("body_displacement", "body_acceleration", "tire_force", "actuator_force",
                 "actuator_force_delayed", "actuator_force_delayed_rate"):
        np.testing.assert_allclose(fmu[name][:n], plain[name][:n], rtol=1e-13, atol=1e-12,
                                   err_msg=name)


def test_paper_defaults_on_the_bump(plant_fmu, controller_fmu):
    """Compensated: stable at 40 ms and x1 RMS below passive. Uncompensated: diverges, and
    the master stops it cleanly with the flag and the time."""
    experiment = Experiment(road=BumpRoad(), stop_time=5.0, step=1e-3, delay=0.04)
    passive = run(plant_fmu, experiment)
    ft = run(plant_fmu, experiment, controller=make_controller("ft", controller_fmu, 0.04))
    nocomp = run(plant_fmu, experiment, controller=make_controller("nocomp", controller_fmu, 0.04))
    rms = {name: r.metrics["body_displacement_rms"] for name, r in
           (("passive", passive), ("ft", ft), ("nocomp", nocomp))}
    print(f"x1 RMS: {rms}; nocomp diverged at {nocomp.diverged_time} s")
    assert ft.success and not ft.diverged and ft.time[-1] == 5.0
    assert abs(ft["body_displacement"][-1]) < 1e-3
    assert rms["ft"] < rms["passive"]
    assert nocomp.diverged and nocomp.success
    assert 0.0 < nocomp.diverged_time < 5.0
    assert np.all(np.isfinite(nocomp["body_displacement"]))
    assert nocomp.time[-1] == pytest.approx(nocomp.diverged_time)


@pytest.mark.parametrize("name,value,fragment", [
    ("kappa", 0.0, "kappa = 0.0 is out of range"),
    ("ell", -1.0, "ell = -1.0 is out of range"),
    ("K", -10.0, "K = -10.0 is out of range"),
    ("Gamma", -1.0, "Gamma = -1.0 is out of range"),
    ("tau_nominal", -0.01, "tau_nominal = -0.01 is out of range"),
    ("fls_centres", "-4,-3,3,4;1,2", "fls_centres"),
    ("fls_centres", "-4,x", "fls_centres = '-4,x' is not a comma-separated list"),
    ("law", "adaptive", "law = 'adaptive' is unknown"),
])
def test_bad_parameters_are_refused_at_initialisation(plant_fmu, controller_fmu, name, value,
                                                      fragment):
    experiment = Experiment(road=BumpRoad(), stop_time=0.01, step=1e-3, delay=0.04)
    result = run(plant_fmu, experiment, controller=ControllerFMU(controller_fmu, {name: value}))
    assert not result.success
    assert "exitInitializationMode" in result.message
    assert fragment in result.message


def test_diagnostics_are_recorded(plant_fmu, controller_fmu):
    experiment = Experiment(road=BumpRoad(), stop_time=0.5, step=1e-3, delay=0.04)
    result = run(plant_fmu, experiment, controller=make_controller("ft", controller_fmu, 0.04))
    for name in ("r", "S", "e_u", "W_norm", "O_norm", "lambda_min_H", "W_hat[1]", "W_hat[64]",
                 "actuator_force_rate", "regression_target"):
        assert name in result.signals
        assert np.all(np.isfinite(result[name][:-1])), name
    # S = K x1 + x2 of the step's inputs (13), recorded at the step's start.
    np.testing.assert_allclose(result["S"][:-1], 10 * result["body_displacement"][:-1]
                               + result["body_velocity"][:-1], rtol=1e-12, atol=1e-15)
    W = np.array([result[f"W_hat[{i}]"] for i in range(1, 65)])
    np.testing.assert_allclose(np.linalg.norm(W[:, :-1], axis=0), result["W_norm"][:-1],
                               rtol=1e-12)


@pytest.mark.parametrize("interpolation,steps,exact,delay", [
    ("linear", None, True, 0.04), ("linear", 0, True, 0.04), ("linear", 1, False, 0.04),
    ("hold", None, True, 0.04), ("hold", 1, True, 0.04), ("hold", 0, False, 0.04),
    ("linear", None, True, 0.0123), ("hold", None, True, 0.0123)])
def test_the_compensator_removes_exactly_the_force_in_the_measured_acceleration(
        plant_fmu, controller_fmu, interpolation, steps, exact, delay):
    """With an exact compensator r = Sdot + Lambda S + e_u (15) carries U(t_k)/m_s and no
    delayed force: r - U/m_s - K x2 - Lambda S is the suspension's own (-F_d - F_s)/m_s, from
    the recorded states. The plant's acceleration at t_k holds the force at the end of the
    last step: U(t_k - tau) when the force is a line (coupling_delay_steps 0), the held
    U(t_k-1 - tau) otherwise (1). The master gives the controller the right one unless the
    parameters name it (steps None); the other is off by one step. A fractional delay is
    interpolated alike by the master's buffer and the controller's own history."""
    experiment = Experiment(road=BumpRoad(), stop_time=1.0, step=1e-3, delay=delay)
    params = {"tau_nominal": delay}
    if steps is not None:
        params["coupling_delay_steps"] = steps
    result = run(plant_fmu, experiment, controller=ControllerFMU(controller_fmu, params),
                 force_interpolation=interpolation)
    assert result.success
    x1, x2 = result["body_displacement"][:-1], result["body_velocity"][:-1]
    stroke = x1 - result["wheel_displacement"][:-1]
    suspension = -(2500.0 * (x2 - result["wheel_velocity"][:-1]) + 18000.0 * stroke
                   + 1000.0 * stroke ** 3) / 600.0  # -(F_d + F_s)/m_s of (56)
    r = result["r"][:-1]
    without_force = r - result["actuator_force"][:-1] / 600.0 - 10.0 * x2 - 10.0 * result["S"][:-1]
    mismatch = np.max(np.abs(without_force - suspension)) / np.max(np.abs(r))
    print(f"{interpolation}, tau = {delay * 1e3:g} ms, coupling_delay_steps = {steps}: relative "
          f"mismatch {mismatch:.2e}, "
          f"x1 RMS {result.metrics['body_displacement_rms']:.5g} m")
    if exact:
        assert mismatch < 1e-12
    else:
        assert mismatch > 1e-3
