"""The full vehicle's delay margin through the FMUs: the run callable of
:func:`cosim.study.delay_margin.delay_margin` for ``VehicleRidePlant`` with the same
controller at every corner (:func:`cosim.engine.vehicle_run.run_vehicle`).

Every run: the flat road on both tracks, the body released at rest from heave, pitch and
roll at once (:class:`VehicleMarginSettings`), each corner's controller with its nominal
delay equal to the actual one (the quarter car's convention), 1 ms. The envelopes of
:data:`VEHICLE_SIGNALS` are fitted (:mod:`cosim.metrics.decay`) and the largest rate
decides:

* ``heave``, ``pitch``, ``roll``: the body's modes. With the default symmetric body
  (a = b, equal tracks) they are uncoupled in the linearised model, so each of these
  signals holds one mode, and a mode that grows shows in its own signal whatever the
  others do. The roll mode is the body's stiffest per unit of inertia (its mass at a
  corner, I_roll / (4 (t/2)^2) = 338 kg, against 600 kg in heave): it has the highest
  frequency and the least delay margin of the three.
* ``suspension_stroke_fl`` ... ``_rr``: each corner's stroke, where the wheel-hop mode
  shows (groundhook's instability in the quarter car).

Why one run with all three, not three runs of one mode each: the release must excite every
mode, since a release in heave alone leaves roll and pitch at zero (to round-off, on a
symmetric body and a road equal on both tracks), and a roll instability is never seen;
the fit is per signal, so one run with all three shows each mode in its own signal at a
third of the cost. The release is sized so that each mode displaces the corners by
:data:`RELEASE_AT_CORNERS` and the corner where all three add up (front left, pitch nose
up) starts at the quarter car's x1(0) = 0.06 m: the margin of a nonlinear loop depends on
the release's amplitude.

The margins, the files and the process pool are :mod:`cosim.study.margin_runs`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from cosim.engine.point import RunPoint
from cosim.engine.vehicle_run import run_vehicle
from cosim.errors import CosimError
from cosim.metrics.decay import FitWindow
from cosim.roads.vehicle import CORNERS
from cosim.study.delay_margin import FreeResponse
from cosim.study.margin_runs import run_problems
from fmu_vehicle.parameters import VehicleParameters

__all__ = ["RELEASE_AT_CORNERS", "VEHICLE_SIGNALS", "VehicleMarginSettings",
           "vehicle_free_responses"]

#: The signals whose envelopes are fitted (the largest rate decides): the body's three
#: modes, and each corner's stroke for the wheel-hop modes.
VEHICLE_SIGNALS = ("heave", "pitch", "roll",
                   *(f"suspension_stroke_{c}" for c in CORNERS))
#: Displacement [m] each mode of the default release gives the corners: a third of the
#: quarter car's x1(0) = 0.06 m, so that the three add up to it at the front left corner.
RELEASE_AT_CORNERS = 0.02
_DEFAULT = VehicleParameters()
#: The default release: heave [m], pitch [rad] (negative: nose up, the front rises) and
#: roll [rad] (positive: left side up), each RELEASE_AT_CORNERS at the corners.
DEFAULT_RELEASE = (RELEASE_AT_CORNERS, -RELEASE_AT_CORNERS / _DEFAULT.a,
                   RELEASE_AT_CORNERS / (0.5 * _DEFAULT.track_front))
#: The plant parameters the release sets (the settings' fields of the same names).
RELEASE_PARAMETERS = ("heave_0", "pitch_0", "roll_0")


@dataclass(frozen=True)
class VehicleMarginSettings:
    """What every controller's margin search on the full vehicle uses (the fields shared
    with :class:`cosim.study.margin_runs.MarginSettings` mean the same)."""

    grid: tuple[float, ...] = tuple(np.round(np.arange(0.0, 0.1601, 0.01), 4))
    """Delays [s] scanned first."""
    tolerance: float = 1e-4
    """Width [s] the bisection narrows the bracket to."""
    max_rounds: int = 10
    stop_time: float = 10.0
    heave_0: float = DEFAULT_RELEASE[0]
    """Initial heave of the centre of mass [m]."""
    pitch_0: float = DEFAULT_RELEASE[1]
    """Initial pitch [rad], nose down positive."""
    roll_0: float = DEFAULT_RELEASE[2]
    """Initial roll [rad], left side up positive."""
    window: FitWindow = FitWindow()
    step: float = 0.001
    parameters: tuple[tuple[str, tuple[tuple[str, object], ...]], ...] = ()
    """Controller parameters per controller name: ``(("ft", (("Gamma", 80.0),)), ...)``."""
    plant_parameters: tuple[tuple[str, float], ...] = ()
    """Other ``VehicleRidePlant`` parameters (geometry, inertias), not the release's."""

    signals = VEHICLE_SIGNALS

    def release(self) -> dict[str, float]:
        """The release, as the plant's parameters (also written to ``delay_margin.json``)."""
        return {name: getattr(self, name) for name in RELEASE_PARAMETERS}

    def recorded(self) -> dict:
        """What ``delay_margin.json``'s settings hold of the model: the release and the
        other plant parameters."""
        return {**self.release(), "vehicle": "full",
                "plant_parameters": dict(self.plant_parameters)}

    def plant(self) -> dict[str, float]:
        """Every ``VehicleRidePlant`` parameter a run sets."""
        return {**dict(self.plant_parameters), **self.release()}

    def problems(self, controllers) -> list[str]:
        """Every problem of the settings with these controllers, without any FMU."""
        problems = list(self.window.problems())
        release = self.release()
        if any(not math.isfinite(v) for v in release.values()):
            problems.append(f"The release must be finite, got {release}.")
        elif sum(v != 0 for v in release.values()) < len(release):
            problems.append(f"The release must displace heave, pitch and roll (a mode not "
                            f"released may be unstable unseen), got {release}.")
        known = {f.name for f in fields(VehicleParameters)} - set(RELEASE_PARAMETERS)
        unknown = sorted(set(dict(self.plant_parameters)) - known)
        if unknown:
            problems.append(f"The plant parameters {', '.join(unknown)} are not "
                            f"VehicleRidePlant's (or are the release's).")
        else:
            problems += VehicleParameters(**self.plant()).validate()
        problems += run_problems(self, controllers, lambda c: RunPoint(
            road="flat", controller=c, delay=self.grid[0] if self.grid else 0.0,
            stop_time=self.stop_time, step=self.step,
            parameters=dict(self.parameters).get(c, ())).controller_problems())
        return list(dict.fromkeys(problems))

    def run_callable(self, controller: str, fmus: dict):
        """The run callable of ``controller`` (:func:`vehicle_free_responses`)."""
        return vehicle_free_responses(controller, fmus, self)


def vehicle_free_responses(controller: str, fmus: dict, settings: VehicleMarginSettings):
    """The run callable of ``controller`` at every corner through ``fmus``
    (``VehicleRidePlant`` and the controller's FMU): its free responses, one run after the
    other in this process."""
    given = dict(dict(settings.parameters).get(controller, ()))

    def run_delays(delays):
        out = []
        for delay in delays:
            result = run_vehicle(fmus, "flat", controller=controller, delay=float(delay),
                                 parameters=given, plant_parameters=settings.plant(),
                                 stop_time=settings.stop_time, step=settings.step)
            if not result.success and not result.diverged:
                raise CosimError(f"The vehicle's run of {controller} at "
                                         f"{delay * 1e3:g} ms failed: {result.message}")
            out.append(FreeResponse(result.time,
                                    {s: result.signals[s] for s in settings.signals},
                                    bool(result.diverged)))
        return out
    return run_delays
