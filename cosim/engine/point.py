"""One run from named settings: :class:`RunPoint` and :func:`run_point`.

A run point is what every many-run tool varies -- the road by name, the controller by
name, the delay, speed, road seed, stop time and step (:data:`cosim.defaults.RUN_DEFAULTS`)
-- plus parameters of the controller FMU and of the plant FMU. ``cosim run``, ``cosim
reproduce`` and ``cosim sweep`` all describe their runs as run points, check them with
:meth:`RunPoint.problems` before any FMU is built, and run them with :func:`run_point`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from cosim import defaults
from cosim.engine.controllers import (
    CONTROLLER_PRESETS,
    SCALAR_DIAGNOSTICS,
    controller_parameters,
    design_settings,
    fmu_of,
    make_controller,
    preset_conflicts,
    scalar_diagnostics,
)
from cosim.engine.experiment import Experiment
from cosim.engine.parameters import check_parameters, parameter_defaults
from cosim.engine.results import SimulationResult
from cosim.engine.wired_master import run_wired
from cosim.engine.wiring import quarter_car_table
from cosim.errors import ConfigurationError, SettingsError
from cosim.metrics import MetricsAccumulator
from cosim.roads import make_road
from fmu_baseline.parameters import GAIN_NAMES

#: Prefix of a setting that names a plant FMU parameter (``plant.x1_0``).
PLANT_PREFIX = "plant."
#: The plant's FMU.
PLANT_FMU = "QuarterCarPlant"
#: The FMUs run points load: the plant and the controller FMUs (each point one of them).
POINT_FMUS = (PLANT_FMU, "SuspensionController", "BaselineController")


def point_fmus(controller: str) -> tuple[str, ...]:
    """The FMUs a run with the controller ``controller`` loads."""
    model = fmu_of(controller)
    return (PLANT_FMU,) if model is None else (PLANT_FMU, model)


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
    lateral_offset: float = 0.0
    """Lateral position v [m] of the long section of an OpenCRG road."""
    past_end: str = "error"
    """A sampled road shorter than the run: 'error' or 'hold' its last height."""

    @classmethod
    def from_settings(cls, settings: dict) -> RunPoint:
        """A point from flat settings: run settings by their names, ``plant.NAME`` for a
        plant parameter, any other name a controller parameter (the sweep's keys). The
        passive controller has no parameters: a sweep that combines it with gains of the
        others runs it without them."""
        run_keys = {f.name for f in fields(cls)} & set(defaults.RUN_DEFAULTS)
        values = {k: v for k, v in settings.items() if k in run_keys}
        for key in ("delay", "speed", "stop_time", "step"):
            if key in values:
                values[key] = float(values[key])
        passive = CONTROLLER_PRESETS.get(values.get("controller", defaults.CONTROLLER),
                                         ()) is None
        return cls(**values,
                   parameters=() if passive else tuple(
                       (k, v) for k, v in settings.items()
                       if k not in run_keys and not k.startswith(PLANT_PREFIX)),
                   plant_parameters=tuple((k[len(PLANT_PREFIX):], v) for k, v in
                                          settings.items() if k.startswith(PLANT_PREFIX)))

    def experiment(self) -> Experiment:
        """The experiment: the road made for this speed and length, the time grid, the delay."""
        road = make_road(self.road, speed=self.speed, duration=self.stop_time, seed=self.seed,
                         lateral_offset=self.lateral_offset)
        return Experiment(road=road, stop_time=self.stop_time, step=self.step, delay=self.delay,
                          past_end=self.past_end)

    def problems(self) -> list[str]:
        """Every problem of the point -- road, time grid, controller, FMU parameter names,
        types, ranges, contradictions and the FMUs' own checks -- each a full sentence,
        found without building or loading an FMU."""
        problems = []
        try:
            problems += self.experiment().problems()
        except ConfigurationError as exc:
            problems.append(str(exc))
        return problems + self.controller_problems() + self.plant_problems()

    def controller_problems(self) -> list[str]:
        """The problems of the controller and its parameters (see :meth:`problems`)."""
        parameters = dict(self.parameters)
        if self.controller not in CONTROLLER_PRESETS:
            return [f"Unknown controller {self.controller!r}; use one of "
                    f"{', '.join(CONTROLLER_PRESETS)}."]
        if fmu_of(self.controller) is None:
            return [f"The {self.controller} controller has no parameters; got "
                    f"{', '.join(sorted(parameters))}."] if parameters else []
        design = design_settings(self.controller)  # the LQR weights: not FMU parameters
        problems = preset_conflicts(self.controller, parameters)
        problems += check_parameters(fmu_of(self.controller),
                                     {k: v for k, v in parameters.items() if k not in design},
                                     f"controller {self.controller}")[1]
        problems += [f"{k} is a weight of the LQR design, a number; {v!r} is not."
                     for k, v in parameters.items() if k in design
                     and (isinstance(v, bool) or not isinstance(v, (int, float)))]
        if design and not problems:
            try:
                controller_parameters(self.controller, self.delay, parameters)
            except (ConfigurationError, ValueError, TypeError) as exc:
                problems.append(f"{exc}")
        return problems

    def plant_problems(self) -> list[str]:
        """The problems of the plant parameters (see :meth:`problems`)."""
        return check_parameters(PLANT_FMU, dict(self.plant_parameters), "plant",
                                PLANT_PREFIX)[1]

    def check(self) -> None:
        """Raise :class:`~cosim.errors.SettingsError` listing every problem of the point."""
        problems = self.problems()
        if problems:
            raise SettingsError(problems, "The run's settings")

    def effective_parameters(self, setting_sources: dict | None = None
                             ) -> dict[str, dict[str, dict]]:
        """Every FMU parameter the run uses, with its value and where the value comes from:
        ``{"controller": {name: {"value": v, "source": s}}, "plant": {...}}``; ``source``
        is ``default`` (the FMU's start value), ``controller`` (what the controller name
        sets), ``delay`` (``tau_nominal`` follows the run's delay) or, for the values of
        ``parameters`` and ``plant_parameters``, what ``setting_sources`` says
        (``{"controller": {name: source}, "plant": {...}}``, e.g. ``--set``), else
        ``setting``; the LQR's gain is ``lqr design`` (designed for its weights)."""
        given = setting_sources or {}

        def settings(group, pairs):
            return {n: {"value": v, "source": given.get(group, {}).get(n, "setting")}
                    for n, v in pairs}

        out = {}
        fmu = fmu_of(self.controller) if self.controller in CONTROLLER_PRESETS else None
        if fmu is not None:
            values = {n: {"value": v, "source": "default"}
                      for n, v in parameter_defaults(fmu).items()}
            values["tau_nominal"] = {"value": self.delay, "source": "delay"}
            values.update({n: {"value": v, "source": "controller"}
                           for n, v in (CONTROLLER_PRESETS[self.controller] or {}).items()})
            if design_settings(self.controller):
                designed = controller_parameters(self.controller, self.delay,
                                                 dict(self.parameters))
                values.update({n: {"value": designed[n], "source": "lqr design"}
                               for n in GAIN_NAMES})
            values.update(settings("controller", self.parameters))
            out["controller"] = values
        plant = {n: {"value": v, "source": "default"}
                 for n, v in parameter_defaults(PLANT_FMU).items()}
        plant.update(settings("plant", self.plant_parameters))
        out["plant"] = plant
        return out


def run_point(point: RunPoint, fmus: dict, *, controller_outputs: list[str] | None = None,
              force_interpolation: str = "linear", **run_options) -> SimulationResult:
    """Run ``point`` with the FMUs ``{model identifier: path}`` (those of
    :func:`point_fmus`): the quarter car's wiring table
    (:func:`cosim.engine.wiring.quarter_car_table`) through
    :func:`cosim.engine.wired_master.run_wired`, with the quarter car's metrics in
    ``result.metrics``. ``controller_outputs`` are the diagnostics to record (None: all),
    ``force_interpolation`` how the plant receives the delayed force; ``run_options``
    (``keep_in_memory``, ``outputs``, ``progress``, ``accumulators``, ``block_rows``) go
    to ``run_wired``.

    The passive controller takes no controller parameters: those of the point are
    ignored for it (a sweep may combine a passive run with gains of the others).
    ``controller_outputs = SCALAR_DIAGNOSTICS`` records the scalar diagnostics of the
    point's controller, whichever it is (:func:`cosim.engine.controllers.scalar_diagnostics`).
    """
    parameters = dict(point.parameters) if point.controller != "passive" else None
    controller = make_controller(point.controller, fmus, point.delay, parameters)
    if controller_outputs == SCALAR_DIAGNOSTICS and parameters is not None:
        controller_outputs = scalar_diagnostics(point.controller)
    experiment = point.experiment()
    table = quarter_car_table(fmus[PLANT_FMU], experiment.road, point.delay, controller,
                              force_interpolation=force_interpolation,
                              diagnostics=controller_outputs,
                              plant_parameters=dict(point.plant_parameters))
    return run_wired(table, experiment, metrics=MetricsAccumulator, **run_options)
