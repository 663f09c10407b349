"""One run from named settings: :class:`RunPoint` and :func:`run_point`.

A run point is what every many-run tool varies -- the road by name, the controller by
name, the delay, speed, road seed, stop time and step (:data:`cosim.defaults.RUN_DEFAULTS`)
-- plus parameters of the controller FMU and of the plant FMU. ``cosim reproduce`` and
``cosim sweep`` both describe their runs as run points and run them with
:func:`run_point`; ``cosim run`` is one run point too.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from cosim import defaults
from cosim.engine.controllers import (SCALAR_DIAGNOSTICS, fmu_of, make_controller,
                                     scalar_diagnostics)
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.engine.results import SimulationResult
from cosim.roads import make_road

#: Prefix of a setting that names a plant FMU parameter (``plant.x1_0``).
PLANT_PREFIX = "plant."
#: The FMUs run points load: the plant and the controller FMUs (each point one of them).
POINT_FMUS = ("QuarterCarPlant", "SuspensionController", "BaselineController")


def point_fmus(controller: str) -> tuple[str, ...]:
    """The FMUs a run with the controller ``controller`` loads."""
    model = fmu_of(controller)
    return ("QuarterCarPlant",) if model is None else ("QuarterCarPlant", model)


@dataclass(frozen=True)
class RunPoint:
    """The settings of one run (defaults: :mod:`cosim.defaults`)."""

    road: str = defaults.ROAD
    """A road name of :func:`cosim.roads.make_road`, or a ``.csv``/``.crg`` path."""
    controller: str = defaults.CONTROLLER
    """A controller name of :data:`cosim.engine.controllers.CONTROLLER_PRESETS`."""
    delay: float = defaults.DELAY
    speed: float = defaults.SPEED
    seed: int | None = defaults.SEED
    stop_time: float = defaults.STOP_TIME
    step: float = defaults.STEP
    parameters: tuple[tuple[str, object], ...] = ()
    """Controller FMU parameters as ``(name, value)`` pairs (hashable)."""
    plant_parameters: tuple[tuple[str, object], ...] = ()
    """Plant FMU parameters as ``(name, value)`` pairs."""

    @classmethod
    def from_settings(cls, settings: dict) -> "RunPoint":
        """A point from flat settings: run settings by their names, ``plant.NAME`` for a
        plant parameter, any other name a controller parameter (the sweep's keys)."""
        run_keys = {f.name for f in fields(cls)} & set(defaults.RUN_DEFAULTS)
        values = {k: v for k, v in settings.items() if k in run_keys}
        for key in ("delay", "speed", "stop_time", "step"):
            if key in values:
                values[key] = float(values[key])
        return cls(**values,
                   parameters=tuple((k, v) for k, v in settings.items()
                                    if k not in run_keys and not k.startswith(PLANT_PREFIX)),
                   plant_parameters=tuple((k[len(PLANT_PREFIX):], v) for k, v in
                                          settings.items() if k.startswith(PLANT_PREFIX)))

    def experiment(self) -> Experiment:
        """The experiment: the road made for this speed and length, the time grid, the delay."""
        road = make_road(self.road, speed=self.speed, duration=self.stop_time, seed=self.seed)
        return Experiment(road=road, stop_time=self.stop_time, step=self.step, delay=self.delay)


def run_point(point: RunPoint, fmus: dict, **run_options) -> SimulationResult:
    """Run ``point`` with the FMUs ``{model identifier: path}`` (those of
    :func:`point_fmus`); ``run_options`` go to :func:`cosim.engine.master.run`.

    The passive controller takes no controller parameters: those of the point are
    ignored for it (a sweep may combine a passive run with gains of the others).
    ``controller_outputs = SCALAR_DIAGNOSTICS`` records the scalar diagnostics of the
    point's controller, whichever it is (:func:`cosim.engine.controllers.scalar_diagnostics`).
    """
    parameters = dict(point.parameters) if point.controller != "passive" else None
    controller = make_controller(point.controller, fmus, point.delay, parameters)
    if run_options.get("controller_outputs") == SCALAR_DIAGNOSTICS and parameters is not None:
        run_options["controller_outputs"] = scalar_diagnostics(point.controller)
    return run(fmus["QuarterCarPlant"], point.experiment(), controller=controller,
               plant_parameters=dict(point.plant_parameters), **run_options)
