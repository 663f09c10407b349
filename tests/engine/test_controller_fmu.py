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


@pytest.mark.parametrize("law,compensation", [("ft", True), ("emod", True), ("ft", False)])
def test_fmu_loop_equals_the_plain_python_loop_of_the_cores(plant_fmu, controller_fmu, law,
                                                            compensation):
    experiment = Experiment(road=BumpRoad(), stop_time=1.0, step=1e-3, delay=0.04)
    params = {"law": law, "delay_compensation": compensation, "tau_nominal": 0.04}
    fmu = run(plant_fmu, experiment, controller=ControllerFMU(controller_fmu, params))
    plain = run_plain(experiment, ControllerParameters(**params))
    assert fmu.success, fmu.message
    # The uncompensated loop diverges: compare up to where the master stopped it (its
    # last row holds the diverged state, without a step's inputs).
    n = len(fmu.time) - (1 if fmu.diverged else 0)
    assert n > 200
    for name in ("body_displacement", "body_acceleration", "tire_force", "actuator_force",
                 "actuator_force_delayed"):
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


@pytest.mark.parametrize("steps", [0, 1])
def test_the_compensator_removes_exactly_the_force_in_the_measured_acceleration(
        plant_fmu, controller_fmu, steps):
    """The plant's acceleration at t_k holds the force applied over [t_k-1, t_k), i.e.
    actuator_force_delayed[k-1]. With coupling_delay_steps = 1 (the default) e_u (14) uses
    exactly that sample, so r = Sdot + Lambda S + e_u carries U(t_k)/m_s and no delayed force:
    the predictor is exact at the sample level. With 0 it is off by one step."""
    experiment = Experiment(road=BumpRoad(), stop_time=1.0, step=1e-3, delay=0.04)
    result = run(plant_fmu, experiment, controller=ControllerFMU(
        controller_fmu, {"coupling_delay_steps": steps, "tau_nominal": 0.04}))
    assert result.success
    e_u = result["e_u"][1:-1]
    in_measurement = (result["actuator_force"][1:-1] - result["actuator_force_delayed"][:-2]) / 600
    mismatch = np.max(np.abs(e_u - in_measurement)) / np.max(np.abs(e_u))
    print(f"coupling_delay_steps = {steps}: relative mismatch {mismatch:.2e}, "
          f"x1 RMS {result.metrics['body_displacement_rms']:.5g} m")
    if steps == 1:
        assert mismatch < 1e-12
    else:
        assert mismatch > 1e-3
