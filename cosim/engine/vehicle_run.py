"""One run of the full vehicle (``VehicleRidePlant``) with a controller at each corner,
by name: :func:`run_vehicle`, over :func:`cosim.engine.wiring.vehicle_table` and
:func:`cosim.engine.wired_master.run_wired`.

``cosim run --vehicle full`` (issue 23, item 3) as a Python function: the road by name
(:func:`cosim.roads.vehicle.make_vehicle_road`, its geometry from the plant's parameters),
a controller name of :data:`cosim.engine.controllers.CONTROLLER_PRESETS` and a delay for
every corner or per corner, the result files of :mod:`cosim.engine.outputs`.

The run's metrics (:mod:`cosim.metrics.vehicle`: each corner's quarter-car metrics, the
body's ISO 2631-1 comfort) are computed from the rows as they are recorded: ``run_wired``
feeds every block of rows to a :class:`~cosim.metrics.vehicle.VehicleMetricsAccumulator`
(its ``metrics``, as the quarter car's :class:`~cosim.metrics.MetricsAccumulator`) and to
any other accumulator (a figure's envelope), so memory stays bounded.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields
from pathlib import Path

from cosim import defaults
from cosim.engine.controllers import fmu_of, make_controller, scalar_diagnostics
from cosim.engine.experiment import Experiment
from cosim.engine.outputs import csv_file
from cosim.engine.results import SimulationResult
from cosim.engine.wired_master import run_wired
from cosim.engine.wiring import Corner, vehicle_table
from cosim.errors import ConfigurationError
from cosim.metrics.vehicle import VehicleMetricsAccumulator
from cosim.roads.vehicle import CORNERS, make_vehicle_road
from fmu_vehicle.parameters import VehicleParameters

__all__ = ["VEHICLE_FMU", "run_vehicle", "vehicle_experiment"]

#: The model identifier of the full-vehicle plant (built by ``build_vehicle_fmu``).
VEHICLE_FMU = "VehicleRidePlant"
#: Rows of a block (handed to the files, the metrics and the progress at once): the blocks
#: the vehicle's results and metrics were recorded with (the quarter car's are 8192).
BLOCK_ROWS = 4096


def _per_corner(value, what: str) -> dict:
    """``value`` for every corner, or a ``{corner: value}`` mapping of every corner."""
    if not isinstance(value, Mapping):
        return dict.fromkeys(CORNERS, value)
    if set(value) != set(CORNERS):
        raise ConfigurationError(f"The {what} per corner must name exactly the corners "
                                 f"{', '.join(CORNERS)}; got {', '.join(map(str, value))}.")
    return dict(value)


def vehicle_experiment(road: str, plant_parameters: dict | None = None, *,
                       speed: float = defaults.SPEED, stop_time: float = 2.0,
                       step: float = defaults.STEP, seed: int | None = defaults.SEED,
                       tracks: str | None = None, bump_side: str = "both",
                       lateral_offset: float = 0.0, past_end: str = "error") -> Experiment:
    """The experiment of a vehicle run, its road the four wheels' (``experiment.road``, a
    :class:`~cosim.roads.vehicle.VehicleRoad` placed by the plant's geometry), checked:
    a :class:`ConfigurationError` names every problem, before any FMU is loaded.
    ``past_end``: "error" (a sampled road must cover the run) or "hold" (each wheel keeps
    its road's last height), as the quarter car's ``Experiment.past_end``."""
    plant_parameters = dict(plant_parameters or {})
    known = {f.name for f in fields(VehicleParameters)}
    unknown = sorted(set(plant_parameters) - known)
    if unknown:
        raise ConfigurationError(f"{VEHICLE_FMU} has no parameter(s) {', '.join(unknown)}.")
    try:
        geometry = VehicleParameters(**plant_parameters).check()
    except (ValueError, TypeError) as exc:
        raise ConfigurationError(f"{VEHICLE_FMU} parameters: {exc}") from None
    vehicle_road = make_vehicle_road(
        road, speed, wheelbase=geometry.wheelbase, track_front=geometry.track_front,
        track_rear=geometry.track_rear, step=step, duration=stop_time, seed=seed,
        lateral_offset=lateral_offset, tracks=tracks, bump_side=bump_side)
    experiment = Experiment(road=vehicle_road, stop_time=stop_time, step=step,
                            past_end=past_end)
    experiment.check()
    return experiment


def run_vehicle(fmus: Mapping[str, str | Path], road: str = "bump", *,
                controller: str | Mapping[str, str] = defaults.CONTROLLER,
                delay: float | Mapping[str, float] = defaults.DELAY,
                parameters: dict | Mapping[str, dict] | None = None,
                plant_parameters: dict | None = None, speed: float = defaults.SPEED,
                stop_time: float = 2.0, step: float = defaults.STEP,
                seed: int | None = defaults.SEED, tracks: str | None = None,
                bump_side: str = "both", lateral_offset: float = 0.0,
                past_end: str = "error", record_weights: bool = False,
                csv: str | Path | None = None, keep_in_memory: bool = True,
                outputs: Callable | None = None, accumulators: Callable | None = None,
                progress: Callable[[float], None] | None = None) -> SimulationResult:
    """Run the full vehicle on the road ``road`` with a controller at each corner.

    Parameters
    ----------
    fmus : mapping
        ``{model identifier: path}`` with ``VehicleRidePlant`` and the controller FMUs the
        corners need (``SuspensionController``, ``BaselineController``).
    controller, delay, parameters :
        One value for every corner, or ``{"fl": ..., "fr": ..., "rl": ..., "rr": ...}``:
        the controller's name, its input delay tau [s] (its nominal delay too, unless
        ``parameters`` set ``tau_nominal``), its FMU parameters.
    plant_parameters : dict
        ``VehicleRidePlant`` parameters; its geometry (``a``, ``b``, ``track_front``,
        ``track_rear``) places the wheels on the road.
    speed, stop_time, step, seed, tracks, bump_side, lateral_offset, past_end :
        The road (:func:`cosim.roads.vehicle.make_vehicle_road`), the time grid, and what a
        sampled road does past its end (:func:`vehicle_experiment`).
    record_weights : bool
        Record every diagnostic of the paper's controller (the 64 weights each), not only
        its scalar ones.
    csv : path, optional
        Stream the result to this CSV file (quoted header, ``time`` first).
    keep_in_memory : bool
        Keep the signals in the result (False for long drives: the metrics and the files
        hold the run).
    outputs : callable, optional
        ``outputs(columns, units, descriptions) -> [OutputFile, ...]``, the result files
        (:func:`cosim.engine.outputs.open_outputs`), besides ``csv``.
    accumulators : callable, optional
        ``accumulators(columns) -> [object, ...]``: objects with ``update(time, chunk)`` fed
        every block of rows (an :class:`~cosim.engine.envelope.Envelope` for a figure).
    progress : callable, optional
        Called with the simulated time reached after every block of rows.

    Returns
    -------
    SimulationResult
        Its ``metrics`` are :meth:`VehicleMetricsAccumulator.result`'s over the rows
        recorded (``{"corners": ..., "body": ..., "pr2_satisfied": ..., ...}``), also when
        the run failed or was interrupted.
    """
    if VEHICLE_FMU not in fmus:
        raise ConfigurationError(f"run_vehicle needs the {VEHICLE_FMU} FMU "
                                 f"(cosim.build.vehicle.build_vehicle_fmu).")
    plant_parameters = dict(plant_parameters or {})
    experiment = vehicle_experiment(road, plant_parameters, speed=speed, stop_time=stop_time,
                                    step=step, seed=seed, tracks=tracks, bump_side=bump_side,
                                    lateral_offset=lateral_offset, past_end=past_end)
    vehicle_road = experiment.road
    names, delays = _per_corner(controller, "controllers"), _per_corner(delay, "delays")
    given = parameters or {}
    per_corner = _per_corner(given, "parameters") if set(given) <= set(CORNERS) and given \
        else dict.fromkeys(CORNERS, given)
    corners = {}
    for c in CORNERS:
        name = names[c]
        made = make_controller(name, fmus, delays[c], dict(per_corner[c]) or None)
        diagnostics = None if record_weights or fmu_of(name) is None \
            else tuple(scalar_diagnostics(name))
        corners[c] = Corner(made, delays[c], diagnostics=diagnostics)
    table = vehicle_table(fmus[VEHICLE_FMU], vehicle_road, corners,
                          plant_parameters=plant_parameters)

    def files(columns, units, descriptions):
        written = list(outputs(columns, units, descriptions)) if outputs else []
        if csv is not None:
            written += csv_file(csv)(columns, units, descriptions)
        return written

    return run_wired(table, experiment, keep_in_memory=keep_in_memory, outputs=files,
                     progress=progress, accumulators=accumulators,
                     metrics=VehicleMetricsAccumulator, block_rows=BLOCK_ROWS)
