"""The closed loop of the master without FMI: the plant and controller cores in a
plain Python loop, with the same step, delay buffer, road and call order.

It is the reference the co-simulation must reproduce to round-off (the FMUs
wrap these cores), and the baseline of the speed benchmarks.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cosim.engine.delay import DelayBuffer, coupling_steps_for
from cosim.engine.experiment import Experiment
from fmu_controller.core import AdaptiveSuspensionController
from fmu_controller.parameters import ControllerParameters
from fmu_plant.quarter_car import OUTPUT_NAMES, QuarterCar, QuarterCarParameters


def run_plain(experiment: Experiment, controller: ControllerParameters | None,
              plant: QuarterCarParameters | None = None, coupling_steps: int | None = None,
              force_interpolation: str = "linear") -> dict:
    """Run the loop of :mod:`cosim.engine.master` on the cores; return ``{name: array}``.

    ``controller=None`` is the passive suspension. The force reaches the plant as in the
    master (``force_interpolation``, :mod:`cosim.engine.delay`), and the controller's
    compensator delay is ``tau_nominal + coupling_steps * h``, by default the steps
    the master gives the controller FMU (0 when the plant receives the force as a line,
    1 when held). Columns: ``time``, the plant outputs, ``actuator_force``,
    ``actuator_force_delayed`` and ``actuator_force_delayed_rate`` (the same meaning as in
    the master's result).
    """
    n = experiment.check()
    h, t0 = experiment.step, experiment.start_time
    buffer = DelayBuffer(experiment.delay, h, force_interpolation)
    if coupling_steps is None:
        coupling_steps = coupling_steps_for(buffer.force_ramps)
    car = QuarterCar(plant or QuarterCarParameters())
    ctrl = None
    if controller is not None:
        ctrl = AdaptiveSuspensionController(
            dataclasses.replace(controller, tau_nominal=controller.tau_nominal
                                + coupling_steps * h), step_size=h, start_time=t0)
    z = np.asarray(experiment.road.height(t0 + np.arange(n + 1) * h), dtype=float).tolist()
    car.road_height = z[0]
    car.road_velocity = (z[1] - z[0]) / h  # the inputs of the first step
    y = car.output_values()
    i_x1, i_x2, i_a = (OUTPUT_NAMES.index(name) for name in
                       ("body_displacement", "body_velocity", "body_acceleration"))
    records = []
    command = 0.0
    for k in range(n + 1):
        delayed, rate = buffer.push_force(command)
        records.append((*y, command, delayed, rate))
        if k == n:
            break
        car.force, car.force_rate, car.road_height = delayed, rate, z[k]
        car.road_velocity = (z[k + 1] - z[k]) / h
        car.advance(h)
        if ctrl is not None:
            command = ctrl.step(y[i_x1], y[i_x2], y[i_a], h)
        y = car.output_values()
    rows = np.array(records, dtype=float)
    out = {"time": t0 + np.arange(n + 1) * h}
    out.update({name: rows[:, i] for i, name in enumerate([
        *OUTPUT_NAMES, "actuator_force", "actuator_force_delayed",
        "actuator_force_delayed_rate"])})
    return out

