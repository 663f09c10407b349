r"""Fixed-step co-simulation master: controller -> input-delay buffer -> plant.

Coupling scheme (Jacobi, fixed step :math:`h`, :math:`t_k = t_0 + k h`)
---------------------------------------------------------------------
At every communication point :math:`t_k` the master

1. reads the plant outputs :math:`y(t_k)` and the controller's force command
   :math:`U(t_k)` (both the results of the previous step, or of the
   initialisation for :math:`k = 0`);
2. pushes :math:`U(t_k)` into the delay buffer and sets the plant's
   ``actuator_force`` to :math:`U(t_k - \tau)` and ``actuator_force_rate`` to
   the slope of the delayed command over :math:`[t_k, t_{k+1}]` (0 when
   :math:`\tau < h`, or with ``force_interpolation="hold"``: see
   :mod:`cosim.engine.delay`), its road inputs to the road over
   :math:`[t_k, t_{k+1}]` (:mod:`cosim.roads`);
3. sets the controller's sensor inputs to :math:`y(t_k)`;
4. steps both FMUs from :math:`t_k` to :math:`t_{k+1}`.

Effective loop delay
--------------------
The controller's output :math:`U` is the integral (23) of :math:`\dot U`, a
state: it does not depend on the inputs set for the coming step (the model
description declares no dependency). :math:`U(t_k)` is therefore available
at :math:`t_k` without a further step, and the plant receives exactly
:math:`U(t_k - \tau)`: the coupling adds no step of its own to the
actuator path, and the effective input delay equals :math:`\tau`. For
:math:`\tau \ge h` the buffer already holds :math:`U(t_{k+1} - \tau)`, and the
plant receives the delayed command as the straight line between the samples
(second order in :math:`h`) instead of holding it over the step (first
order). What remains is what any sampled-data controller has: the controller
sees :math:`y(t_k)` during :math:`[t_k, t_{k+1})`.

The plant's acceleration at :math:`t_k` then contains the force at the end of
the line, :math:`U(t_k - \tau)`, or with a hold that of the step before,
:math:`U(t_{k-1} - \tau)`; the master sets the controller's
``coupling_delay_steps`` to match (0 or 1, :func:`cosim.engine.delay.coupling_steps_for`)
unless the controller's parameters give it.

A controller whose force output depends directly on its inputs would need
its output read after its step, one step late; the master refuses such an
FMU rather than silently adding a step (see :func:`check_no_feedthrough`).

Recorded signals
----------------
Row :math:`k` of the result holds the plant outputs at :math:`t_k`, the road
and forces applied over :math:`[t_k, t_{k+1})` (the delayed force and its
rate), and the controller's
diagnostic outputs of that step (read after it, recorded at its start). The
last row, at the stop time, has the final plant outputs and command; the
controller's step diagnostics there are NaN (no step follows).

The run is the quarter car's wiring table (:func:`cosim.engine.wiring.quarter_car_table`)
through the master for N controllers, :func:`cosim.engine.wired_master.run_wired`, whose
loop runs in C with native FMUs and in Python with pythonfmu FMUs.

Failures
--------
Discard, Error or Fatal from any FMU, an exception, a non-finite value or an
interruption (Ctrl-C) stop the run; the samples computed so far are kept in
the result, with ``success = False`` and a message naming the FMU, the time
and the reason. A state beyond the divergence limit stops it with
``diverged = True``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from cosim.engine.connections import (
    COUPLING_PARAMETER,
    DELAYED_CONNECTION,
    DELAYED_RATE_INPUT,
    MASTER_UNITS,
    ROAD_INPUTS,
    SENSOR_CONNECTIONS,
    check_no_feedthrough,
)
from cosim.engine.experiment import ControllerFMU, Experiment, ForceCommand
from cosim.engine.results import SimulationResult
from cosim.engine.wired_master import BLOCK_ROWS, run_wired
from cosim.engine.wiring import quarter_car_table
from cosim.metrics import MetricsAccumulator

__all__ = ["COUPLING_PARAMETER", "DELAYED_CONNECTION", "DELAYED_RATE_INPUT", "MASTER_UNITS",
           "ROAD_INPUTS", "SENSOR_CONNECTIONS",
           "check_no_feedthrough", "run"]


def run(plant_fmu: str | Path, experiment: Experiment, *,
        controller: ControllerFMU | ForceCommand | None = None,
        plant_parameters: dict | None = None, keep_in_memory: bool = True,
        controller_outputs: list[str] | None = None,
        block_rows: int = BLOCK_ROWS, force_interpolation: str = "linear",
        outputs: Callable | None = None, progress: Callable[[float], None] | None = None,
        accumulators: Callable | None = None) -> SimulationResult:
    """Run one closed-loop (or open-loop) co-simulation.

    Parameters
    ----------
    plant_fmu : path
        The ``QuarterCarPlant`` FMU.
    experiment : Experiment
        Time grid, delay and road.
    controller : ControllerFMU, ForceCommand or None
        The controller FMU, an open-loop command, or None for passive (U = 0).
    plant_parameters : dict
        Parameter values of the plant FMU, by name.
    keep_in_memory : bool
        Keep the signals in the returned result (False for long drives: the
        result then holds the metrics only, and the files of ``outputs`` the data).
    controller_outputs : list of str, optional
        Controller diagnostic outputs to record (default: all of them, the 64
        ``W_hat[i]`` included; reading fewer makes each step cheaper).
    block_rows : int
        Communication points stepped per block (the result does not depend on it).
    force_interpolation : str
        How the plant receives the delayed force over a step, "linear" or "hold"
        (:data:`cosim.engine.delay.FORCE_INTERPOLATIONS`).
    outputs : callable, optional
        ``outputs(columns, units, descriptions) -> [OutputFile, ...]``: the result files
        to write while the run goes (:func:`cosim.engine.outputs.open_outputs`; one CSV
        file: :func:`cosim.engine.outputs.csv_file`).
    progress : callable, optional
        Called with the simulated time reached after every block.
    accumulators : callable, optional
        ``accumulators(columns) -> [object, ...]``: objects with ``update(time, chunk)``
        fed every block of rows, besides the metrics (e.g. an
        :class:`~cosim.engine.envelope.Envelope` for a picture of the run).

    Returns
    -------
    SimulationResult
        Never raises for a failure during the run: ``success`` and
        ``message`` say what happened, the samples so far are kept (and
        written). Configuration errors (bad settings, missing files or
        variables) raise :class:`ConfigurationError` before anything runs.
    """
    controller = controller if controller is not None else ForceCommand.passive()
    table = quarter_car_table(plant_fmu, experiment.road, experiment.delay, controller,
                              force_interpolation=force_interpolation,
                              diagnostics=controller_outputs,
                              plant_parameters=plant_parameters)
    return run_wired(table, experiment, keep_in_memory=keep_in_memory, outputs=outputs,
                     progress=progress, accumulators=accumulators, metrics=MetricsAccumulator,
                     block_rows=block_rows)
