"""Shared pieces of the third-party host tests (tests/interop/test_hosts_*.py, test_ssp*.py):
the experiment, the project master's result for it, and same-scheme references.

The fixtures of the SSP and of the master's result are in tests/interop/conftest.py; a test
about pythonfmu itself is marked :data:`python_only`."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cosim.engine.controllers import make_controller
from cosim.engine.delay import DelayBuffer, coupling_steps_for
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.interop.ssp import delay_ramps
from cosim.roads import BumpRoad, SampledRoad

#: The host experiment: 1 s of the default run (bump, tau = 40 ms, h = 1 ms).
STOP, STEP, DELAY = 1.0, 0.001, 0.04
N = round(STOP / STEP)
#: Plant and controller settings that differ from the FMUs' defaults, so that a host which
#: ignored the SSP's parameter set would not agree.
PLANT_SET = {"x1_0": 0.05}
CONTROLLER_SET = {"Gamma": 60.0}
SENSORS = ("body_displacement", "body_velocity", "body_acceleration")
#: A host's native loop against the Python flavour's master, relative to each signal's peak:
#: the closed-loop back-to-back tolerance (tests/native/test_native_closed_loop.py, issue 21
#: item 7); the native controller differs from the Python core by about 1e-15 of the peak.
NATIVE_VS_PYTHON = 1e-9
#: A test about the pythonfmu flavour only (libpython, the embedded interpreter, the
#: bundled slave modules): the ``flavour`` fixture gets "python" alone.
python_only = pytest.mark.parametrize("flavour", ["python"], indirect=True)


def experiment(road=None) -> Experiment:
    return Experiment(road=road or BumpRoad(), stop_time=STOP, step=STEP, delay=DELAY)


def late_bump(start: float = 0.1) -> SampledRoad:
    """The bump starting at ``start`` (flat before), sampled at the communication points,
    so that every signal of the loop is exactly zero at t = 0."""
    t = np.arange(N + 2) * STEP
    return SampledRoad(t, BumpRoad().height(t - start), name=f"bump from {start:g} s")


def master(fmus, exp: Experiment, plant=None, controller=None, **run_options):
    """The project master's closed loop (the ft controller, tau_nominal = tau)."""
    ctrl = make_controller("ft", fmus["SuspensionController"], exp.delay, controller)
    result = run(fmus["QuarterCarPlant"], exp, controller=ctrl, plant_parameters=plant,
                 controller_outputs=[], **run_options)
    assert result.success, result.message
    return result


def zero_start_jacobi(exp: Experiment, plant: dict | None = None,
                      controller: dict | None = None) -> dict[str, np.ndarray]:
    """The closed loop on the cores, as a Jacobi master that never reads the initial outputs
    (fmpy.ssp): during the first step every connected input is 0. Rows at t_1 ... t_n.
    The delayed force and its rate over each step are those of the exported SSP's delay FMU
    (a line when tau >= 2h), and the controller's coupling steps match them."""
    from fmu_controller.core import AdaptiveSuspensionController
    from fmu_controller.parameters import ControllerParameters
    from fmu_plant.quarter_car import QuarterCar, QuarterCarParameters

    h, n = exp.step, exp.n_steps
    car = QuarterCar(QuarterCarParameters(**(plant or {})))
    params = ControllerParameters(**{"tau_nominal": exp.delay, "law": "ft", **(controller or {})})
    linear = delay_ramps(exp.delay, h)
    ctrl = AdaptiveSuspensionController(
        dataclasses.replace(params, tau_nominal=params.tau_nominal
                            + coupling_steps_for(linear) * h), step_size=h)
    buffer = DelayBuffer(exp.delay, h, "linear" if linear else "hold")
    z = exp.road.height(np.arange(n + 1) * h)
    y = car.outputs()
    command = 0.0
    rows = {name: np.empty(n) for name in [*y, "actuator_force"]}
    for k in range(n):
        delayed, rate = buffer.push_force(command)
        if k == 0:
            sensors, z_k, v_k, rate = (0.0, 0.0, 0.0), 0.0, 0.0, 0.0
        else:
            sensors = tuple(y[s] for s in SENSORS)
            z_k, v_k = float(z[k]), (float(z[k + 1]) - float(z[k])) / h
        car.force, car.force_rate, car.road_height, car.road_velocity = delayed, rate, z_k, v_k
        car.advance(h)
        command = ctrl.step(*sensors, h)
        y = car.outputs()
        for name, value in y.items():
            rows[name][k] = value
        rows["actuator_force"][k] = command
    return rows


def rel_error(a, b) -> float:
    """max |a - b| / max |b|."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
