r"""The wiring table of a master for N controllers: what feeds which input, as data.

A run of :func:`cosim.engine.wired_master.run_wired` is one plant FMU and any number of
controllers, each described by a :class:`ControllerWiring` row:

* its controller: a :class:`~cosim.engine.experiment.ControllerFMU` with its parameters
  (law, gains, ...), an open-loop :class:`~cosim.engine.experiment.ForceCommand`, or
  passive (``U = 0``);
* its own input delay :math:`\tau` and how the plant receives the delayed force over a
  step (``force_interpolation``, :mod:`cosim.engine.delay`): each row gets its own
  :class:`~cosim.engine.delay.DelayBuffer`, the delay line the quarter car's master uses;
* its sensors: which plant output feeds which controller input (its own corner's);
* the plant inputs its delayed force and that force's rate over a step drive;
* the suffix of its columns in the result (``actuator_force_fl``, ``S_fl``, ...).

Each plant road input pair (height and slope over the step) is a :class:`RoadWiring` row
with the road that feeds it. The :class:`WiringTable` adds the plant FMU, its parameters
and the plant outputs the divergence guard watches. Nothing in the master knows of a
quarter car or of corners: :func:`quarter_car_table` and :func:`vehicle_table` only fill
tables.

:meth:`WiringTable.problems` finds what is wrong in the table itself (duplicates, an input
driven twice); what the FMUs have is checked when they are loaded
(:func:`cosim.engine.wired_master.run_wired`): every name exists, every plant input and
every controller input is driven by exactly one row.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from cosim.engine.connections import SENSOR_CONNECTIONS
from cosim.engine.delay import FORCE_INTERPOLATIONS
from cosim.engine.experiment import ControllerFMU, ForceCommand
from cosim.engine.fmu_instance import cached_model_description
from cosim.errors import ConfigurationError
from cosim.roads import Road

__all__ = ["ControllerWiring", "RoadWiring", "WiringTable", "quarter_car_table",
           "vehicle_table"]

#: The controller output that is the force command (no direct feedthrough).
FORCE_OUTPUT = "actuator_force"
#: The quarter car's (and each vehicle corner's) outputs the divergence guard watches.
GUARDED_OUTPUTS = ("body_displacement", "suspension_stroke")
#: The quarter car's outputs first in its result when no controller FMU senses them (the
#: paper's controller's sensors, :data:`cosim.engine.connections.SENSOR_CONNECTIONS`).
QUARTER_CAR_SENSED = tuple(p.split(".", 1)[1] for p, _ in SENSOR_CONNECTIONS)
#: The quarter car's guard, as its messages say it.
QUARTER_CAR_GUARD = "|body displacement| or |suspension stroke|"


@dataclass(frozen=True)
class ControllerWiring:
    """One controller instance: what it is, its delay, what it senses and drives."""

    name: str
    """Instance name, in messages and as the FMU instance name (``"fl"``)."""
    controller: ControllerFMU | ForceCommand | None
    """The controller FMU with its parameters, an open-loop command, or None (passive)."""
    delay: float
    """Its input delay tau [s] (its own delay buffer)."""
    force_input: str
    """The plant input the delayed force drives (``"actuator_force_fl"``)."""
    rate_input: str
    """The plant input of the delayed force's slope over the step."""
    sensors: tuple[tuple[str, str], ...] = ()
    """``(plant output, controller input)`` pairs: every input of the controller FMU."""
    suffix: str = ""
    """Appended to the names of its columns (``"_fl"``; ``""`` for a single controller)."""
    force_interpolation: str = "linear"
    """How the plant receives the delayed force, one of ``FORCE_INTERPOLATIONS``."""
    diagnostics: tuple[str, ...] | None = None
    """The controller outputs to record besides the force (None: all of them)."""
    force_output: str = FORCE_OUTPUT

    @property
    def is_fmu(self) -> bool:
        return isinstance(self.controller, ControllerFMU)

    def command(self) -> ForceCommand:
        """The open-loop command of a row without a controller FMU (passive for None)."""
        return self.controller if isinstance(self.controller, ForceCommand) else \
            ForceCommand.passive()

    def column(self, base: str) -> str:
        return f"{base}{self.suffix}"


@dataclass(frozen=True)
class RoadWiring:
    """A plant road input pair and the road that feeds it: the height at ``t_k`` and the
    slope over ``[t_k, t_k+1]``, as for the quarter car (see :mod:`cosim.engine.master`)."""

    height_input: str
    velocity_input: str
    road: Road


@dataclass(frozen=True)
class WiringTable:
    """One plant FMU, its controllers and its roads (see the module docstring)."""

    plant: Path
    controllers: tuple[ControllerWiring, ...]
    roads: tuple[RoadWiring, ...]
    guarded: tuple[str, ...] = ()
    """Plant outputs whose magnitude beyond the divergence limit stops the run as diverged."""
    plant_parameters: dict = field(default_factory=dict)
    leading: tuple[str, ...] = ()
    """Plant outputs that come first among the result's columns, in the plant's order (the
    others follow in that order): the quarter car's sensed outputs, as its files always
    had them."""
    guard_description: str = "a guarded output"
    """What the message of a diverged run says exceeded the divergence limit."""

    def problems(self) -> list[str]:
        """Every problem of the table itself, each a full sentence (empty when it can run)."""
        problems = []
        names = Counter(c.name for c in self.controllers)
        problems += [f"The controller instance name {n!r} appears {k} times in the wiring "
                     f"table; each instance needs its own." for n, k in names.items() if k > 1]
        suffixes = Counter(c.suffix for c in self.controllers)
        problems += [f"The column suffix {s!r} appears {k} times in the wiring table; the "
                     f"columns of the controllers would collide." for s, k in suffixes.items()
                     if k > 1]
        driven = Counter([*(i for r in self.roads for i in (r.height_input, r.velocity_input)),
                          *(i for c in self.controllers for i in (c.force_input,
                                                                  c.rate_input))])
        problems += [f"The plant input {i!r} is driven {k} times in the wiring table; "
                     f"each input takes one source." for i, k in driven.items() if k > 1]
        for c in self.controllers:
            if c.force_interpolation not in FORCE_INTERPOLATIONS:
                problems.append(f"Controller {c.name!r}: the force interpolation must be one "
                                f"of {', '.join(FORCE_INTERPOLATIONS)}, got "
                                f"{c.force_interpolation!r}.")
            if not (isinstance(c.delay, (int, float)) and c.delay >= 0):
                problems.append(f"Controller {c.name!r}: the delay must be a number >= 0 s, "
                                f"got {c.delay!r}.")
            if not c.is_fmu and c.sensors:
                problems.append(f"Controller {c.name!r} has no FMU, so no inputs, but the "
                                f"table gives it sensors {[s for s, _ in c.sensors]}.")
            inputs = Counter(i for _, i in c.sensors)
            problems += [f"Controller {c.name!r}: its input {i!r} is fed {k} times."
                         for i, k in inputs.items() if k > 1]
        for r in self.roads:
            if not hasattr(r.road, "height"):
                problems.append(f"The road of {r.height_input!r} is not a road (no height "
                                f"function): {r.road!r}.")
        return problems

    def check(self) -> None:
        """Raise :class:`ConfigurationError` naming every problem of :meth:`problems`."""
        problems = self.problems()
        if problems:
            raise ConfigurationError(" ".join(problems))


def _inputs_of(controller) -> list[str]:
    """The input names of a controller FMU (none for an open-loop or passive row)."""
    if not isinstance(controller, ControllerFMU):
        return []
    path = Path(controller.path)
    if not path.is_file():
        raise ConfigurationError(f"FMU file {str(path)!r} does not exist.")
    return [v.name for v in cached_model_description(path).modelVariables
            if v.causality == "input"]


def quarter_car_table(plant_fmu: str | Path, road: Road, delay: float,
                      controller: ControllerFMU | ForceCommand | None = None, *,
                      force_interpolation: str = "linear",
                      diagnostics: list[str] | None = None,
                      plant_parameters: dict | None = None) -> WiringTable:
    """The quarter car as a table: N = 1, each controller input fed by the plant output
    of the same name, no column suffix; the sensed outputs first among the columns, and
    the guard's message, as :func:`cosim.engine.master.run` has always written them."""
    inputs = _inputs_of(controller)
    row = ControllerWiring(
        name="controller", controller=controller, delay=delay,
        force_input="actuator_force", rate_input="actuator_force_rate",
        sensors=tuple((n, n) for n in inputs),
        force_interpolation=force_interpolation,
        diagnostics=None if diagnostics is None else tuple(diagnostics))
    return WiringTable(plant=Path(plant_fmu), controllers=(row,),
                       roads=(RoadWiring("road_height", "road_velocity", road),),
                       guarded=GUARDED_OUTPUTS, plant_parameters=dict(plant_parameters or {}),
                       leading=tuple(inputs) if inputs else QUARTER_CAR_SENSED,
                       guard_description=QUARTER_CAR_GUARD)


@dataclass(frozen=True)
class Corner:
    """What sits at one corner of the vehicle for :func:`vehicle_table`."""

    controller: ControllerFMU | ForceCommand | None
    delay: float
    force_interpolation: str = "linear"
    diagnostics: tuple[str, ...] | None = None


def vehicle_table(plant_fmu: str | Path, roads, corners: dict[str, Corner], *,
                  plant_parameters: dict | None = None) -> WiringTable:
    """The full vehicle (``VehicleRidePlant``) as a table: one row per corner of
    ``corners`` (``{"fl": Corner(...), ...}``, every corner of ``roads``), each controller
    input ``n`` fed by the plant output ``n_<corner>``, its force driving
    ``actuator_force_<corner>``; each road input pair ``road_height_<corner>`` fed by
    ``roads.corners[corner]`` (a :class:`cosim.roads.vehicle.VehicleRoad`)."""
    missing = [c for c in roads.corners if c not in corners]
    unknown = [c for c in corners if c not in roads.corners]
    if missing or unknown:
        raise ConfigurationError(f"The vehicle needs exactly the corners "
                                 f"{', '.join(roads.corners)}; missing {missing}, "
                                 f"unknown {unknown}.")
    rows = tuple(ControllerWiring(
        name=c, controller=corner.controller, delay=corner.delay,
        force_input=f"actuator_force_{c}", rate_input=f"actuator_force_rate_{c}",
        sensors=tuple((f"{n}_{c}", n) for n in _inputs_of(corner.controller)),
        suffix=f"_{c}", force_interpolation=corner.force_interpolation,
        diagnostics=corner.diagnostics) for c, corner in corners.items())
    return WiringTable(
        plant=Path(plant_fmu), controllers=rows,
        roads=tuple(RoadWiring(f"road_height_{c}", f"road_velocity_{c}", road)
                    for c, road in roads.corners.items()),
        guarded=tuple(f"{g}_{c}" for c in roads.corners for g in GUARDED_OUTPUTS),
        plant_parameters=dict(plant_parameters or {}))
