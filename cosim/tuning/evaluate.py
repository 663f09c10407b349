r"""How ``cosim tune`` judges one setting of the gains: its runs, objectives and constraints.

A setting is run on the scenario (:class:`Scenario`, from rest) three times, at the actual
input delays 0.75, 1 and 1.25 times the nominal delay, with the controller's nominal delay
``tau_nominal`` held at the nominal value in all three (the delay is mis-estimated by
±25 %). The run at the nominal delay gives the objectives. Constraints (:class:`Limits`):

=========================  ==========================================  =================
constraint                 value (Optuna's convention: <= 0 feasible)  run
=========================  ==========================================  =================
``pr2`` (PR2, eq. 5)       ``tire_load_ratio_peak - 1``                nominal delay
``pr3`` (PR3, eq. 6)       ``suspension_stroke_peak - z_max``          nominal delay
``force``                  ``actuator_force_peak - force_limit``       nominal delay
``stable_<f>``             the growth rate over its limit, below        each delay
=========================  ==========================================  =================

``stable_<f>`` uses the run's ``stable`` metric (not diverged, stroke envelope growth rate
at most :data:`cosim.metrics.accumulator.GROWTH_RATE_LIMIT`); its value is
``rate - limit`` (negative for a stable run; 0 when the run has no rate), and for a run
that diverged or failed :data:`UNSTABLE_VIOLATION` more, so that Optuna's constrained
domination ranks a diverging setting behind a slowly growing one. PR2 and PR3 are strict
inequalities: a peak exactly at its limit is infeasible (told to Optuna as the smallest
positive violation).

A run that raised or stopped with an error makes the setting infeasible, with the reason
in ``error``; a run that diverged is a result (infeasible through ``stable_<f>``).
"""

from __future__ import annotations

import math
import shlex
import sys
from dataclasses import dataclass, field

from cosim import defaults
from cosim.engine.point import PLANT_PREFIX, RunPoint
from cosim.metrics.accumulator import GROWTH_RATE_LIMIT

__all__ = ["DEFAULT_FORCE_LIMIT", "DELAY_FACTORS", "Evaluation", "Limits",
           "Scenario", "UNSTABLE_VIOLATION", "evaluate"]

#: Actual delay over nominal delay of the three runs of a setting (the first is nominal).
DELAY_FACTORS = (1.0, 0.75, 1.25)
#: Added to the stability violation of a run that diverged or failed [1/s].
UNSTABLE_VIOLATION = 1.0
#: Default force limit |U| <= 3 kN: about half the weight on the body (m_s g = 5.9 kN).
#: Passive-like controllers need well under 1 kN on the default scenario (skyhook 0.69,
#: LQR 0.60 kN), the paper's controller with its own gains 4.5 kN.
DEFAULT_FORCE_LIMIT = 3000.0
#: Digits kept of a scaled delay (0.04 * 0.75 is 0.03).
DELAY_DIGITS = 12


@dataclass(frozen=True)
class Scenario:
    """The runs a setting is judged on. Defaults: ISO 8608 class C at 20 m/s (a country
    road at 72 km/h), 10 s, road seed 0, tau = 40 ms (the paper's), h = 1 ms, from rest."""

    road: str = "iso8608-C"
    speed: float = 20.0
    stop_time: float = 10.0
    road_seed: int = 0
    delay: float = defaults.DELAY
    step: float = defaults.STEP
    controller_settings: tuple[tuple[str, object], ...] = ()
    """Controller settings every run of the tuned controller holds (``--set NAME=V``)."""
    plant_settings: tuple[tuple[str, object], ...] = (("x1_0", 0.0),)
    """Plant parameters of every run (from rest: x1(0) = 0)."""

    def point(self, controller: str, gains: dict | None = None, factor: float = 1.0,
              settings: bool = True) -> RunPoint:
        """The run of ``controller`` with ``gains`` at ``factor`` times the nominal delay,
        ``tau_nominal`` held at the nominal delay; ``settings`` adds the tuned
        controller's fixed settings (False for a reference of another controller)."""
        parameters = {**(dict(self.controller_settings) if settings else {}), **(gains or {})}
        if controller != "passive" and factor != 1.0:
            parameters.setdefault("tau_nominal", self.delay)
        return RunPoint(road=self.road, controller=controller,
                        delay=round(self.delay * factor, DELAY_DIGITS), speed=self.speed,
                        seed=self.road_seed, stop_time=self.stop_time, step=self.step,
                        parameters=tuple(parameters.items()) if controller != "passive" else (),
                        plant_parameters=self.plant_settings)

    def points(self, controller: str, gains: dict | None = None,
               settings: bool = True) -> list[RunPoint]:
        """The runs of a setting, one per :data:`DELAY_FACTORS`."""
        return [self.point(controller, gains, f, settings) for f in DELAY_FACTORS]

    def run_command(self, controller: str, gains: dict | None = None) -> str:
        """The shell command of the nominal run of ``gains`` (the fixed settings included):
        a ``cosim run`` that reproduces the run's metrics exactly (every run takes one BLAS
        thread, :func:`cosim.engine.master.run`, as on the Dask workers)."""
        point = self.point(controller, gains)
        words = ["cosim", "run", "--controller", controller, "--road", point.road, "--speed",
                 repr(point.speed), "--stop-time", repr(point.stop_time), "--seed",
                 str(point.seed), "--delay", repr(point.delay), "--step", repr(point.step)]
        for name, value in point.plant_parameters:
            words += ["--set", f"{PLANT_PREFIX}{name}={_text(value)}"]
        for name, value in point.parameters:
            words += ["--set", f"{name}={_text(value)}"]
        return shlex.join(words)


def _text(value) -> str:
    """A setting as ``--set`` reads it back to the same value (floats in their shortest
    round-trip form, always with a point or exponent)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value)) if isinstance(value, float) else str(value)


@dataclass(frozen=True)
class Limits:
    """The constraints' limits."""

    tire_load_ratio: float = 1.0
    """PR2 (5): the tire-load ratio stays below it."""
    stroke: float = defaults.Z_MAX
    """PR3 (6): the suspension stroke stays below z_max [m]."""
    force: float = DEFAULT_FORCE_LIMIT
    """|U| at most this [N]."""


def factor_label(factor: float) -> str:
    """``0.75`` -> ``"0.75"``, ``1.0`` -> ``"1"``: the suffix of a per-delay column."""
    return f"{factor:g}"


#: The columns of the constraint values, in order.
CONSTRAINT_COLUMNS = ("tire_load_ratio_peak", "suspension_stroke_peak", "actuator_force_peak",
                      *(f"growth_rate_{factor_label(f)}" for f in sorted(DELAY_FACTORS)),
                      *(f"stable_{factor_label(f)}" for f in sorted(DELAY_FACTORS)))


@dataclass
class Evaluation:
    """What the runs of a setting gave."""

    metrics: dict
    """The metrics of the run at the nominal delay (empty if it raised)."""
    constraints: dict
    """The values of :data:`CONSTRAINT_COLUMNS` (None where a run gave none)."""
    violations: dict[str, float] = field(default_factory=dict)
    """Constraint name -> value for Optuna (<= 0 feasible; the module docstring)."""
    feasible: bool = False
    violated: list[str] = field(default_factory=list)
    """The names of the constraints not met."""
    error: str = ""
    """Why a run failed ("" if every run completed or diverged)."""

    def value(self, name: str) -> float:
        """A metric of the nominal run as a float (NaN if missing)."""
        value = self.metrics.get(name)
        return float(value) if isinstance(value, (int, float)) else math.nan


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _strict(excess: float) -> float:
    """A violation of a strict inequality: an excess of exactly 0 is violated."""
    return sys.float_info.min if excess == 0.0 else excess


def stability_violation(metrics: dict, error: str) -> float:
    """The ``stable_<f>`` value of a run (module docstring)."""
    rate = metrics.get("suspension_stroke_growth_rate")
    excess = rate - GROWTH_RATE_LIMIT if _finite(rate) else 0.0
    if metrics.get("stable") and not error:
        return min(excess, 0.0)
    broken = error or metrics.get("diverged") or not metrics.get("success", False)
    return max(excess, 0.0) + (UNSTABLE_VIOLATION if broken else 0.0)


def evaluate(records: list[dict | None], limits: Limits) -> Evaluation:
    """The :class:`Evaluation` of a setting from the records of its runs (in the order of
    :data:`DELAY_FACTORS`; each ``{"metrics", "error"}`` as
    :func:`cosim.sweep.execute.execute_run` returns, None for a run not done)."""
    records = [r if r is not None else {"metrics": {}, "error": "not run"} for r in records]
    nominal = records[0]["metrics"]
    errors = [f"at {factor_label(f)} x the delay: {r['error']}"
              for f, r in zip(DELAY_FACTORS, records) if r["error"]]
    constraints = {name: nominal.get(name) for name in CONSTRAINT_COLUMNS[:3]}
    violations = {}
    for name, metric, limit in (("pr2", "tire_load_ratio_peak", limits.tire_load_ratio),
                                ("pr3", "suspension_stroke_peak", limits.stroke)):
        value = nominal.get(metric)
        violations[name] = _strict(value - limit) if _finite(value) else UNSTABLE_VIOLATION
    force = nominal.get("actuator_force_peak")
    violations["force"] = force - limits.force if _finite(force) else UNSTABLE_VIOLATION
    for factor, record in sorted(zip(DELAY_FACTORS, records)):
        label = factor_label(factor)
        m = record["metrics"]
        constraints[f"growth_rate_{label}"] = m.get("suspension_stroke_growth_rate")
        constraints[f"stable_{label}"] = bool(m.get("stable")) and not record["error"]
        violations[f"stable_{label}"] = stability_violation(m, record["error"])
    violated = [name for name, value in violations.items() if value > 0]
    return Evaluation(metrics=nominal, constraints=constraints, violations=violations,
                      feasible=not violated and not errors, violated=violated,
                      error="; ".join(errors))
