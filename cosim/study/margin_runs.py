"""The quarter car's delay margin through the FMUs: the run callable of
:func:`cosim.study.delay_margin.delay_margin`, one margin per controller, the files.

Every run: the flat road, the plant released from x1(0) (default 0.06 m, the paper's) at
rest, the controller's nominal delay equal to the actual one, 1 ms, the envelopes of the
body displacement x1 and of the suspension stroke x1 - x3 fitted (:mod:`cosim.metrics.decay`),
the larger rate deciding. Controllers run in parallel processes, each its
grid and bisection in its process.
"""

from __future__ import annotations

import csv
import json
import math
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.engine.controllers import BASELINES
from cosim.engine.point import RunPoint, run_point
from cosim.engine.results import json_ready
from cosim.errors import ConfigurationError
from cosim.interrupts import map_in_processes
from cosim.metrics.decay import FitWindow
from cosim.study.delay_margin import DelayMargin, FreeResponse, delay_margin

#: The controllers measured by default (passive has no loop through the delay).
MARGIN_CONTROLLERS = ("ft", "nocomp", "emod", *BASELINES)
#: The signals whose envelopes are fitted (the larger rate decides): the body's mode shows
#: in x1, the wheel's (groundhook's instability) in the stroke x1 - x3.
SIGNALS = ("body_displacement", "suspension_stroke")


@dataclass(frozen=True)
class MarginSettings:
    """What every controller's margin search uses."""

    grid: tuple[float, ...] = tuple(np.round(np.arange(0.0, 0.1601, 0.01), 4))
    """Delays [s] scanned first."""
    tolerance: float = 1e-4
    """Width [s] the bisection narrows the bracket to."""
    max_rounds: int = 10
    stop_time: float = 10.0
    x1_0: float = 0.06
    """Initial body displacement [m] (the release)."""
    window: FitWindow = FitWindow()
    step: float = 0.001
    parameters: tuple[tuple[str, tuple[tuple[str, object], ...]], ...] = ()
    """Controller parameters per controller name: ``(("ft", (("Gamma", 80.0),)), ...)``."""
    plant_parameters: tuple[tuple[str, float], ...] = ()
    """Other ``QuarterCarPlant`` parameters (masses, spring, damper), not the release's."""

    signals = SIGNALS

    def release(self) -> dict[str, float]:
        """The release, as the plant's parameters (also written to ``delay_margin.json``)."""
        return {"x1_0": self.x1_0}

    def recorded(self) -> dict:
        """What ``delay_margin.json``'s settings hold of the model: the release and the
        other plant parameters."""
        return {**self.release(), "plant_parameters": dict(self.plant_parameters)}

    def run_callable(self, controller: str, fmus: dict):
        """The run callable of ``controller`` (:func:`fmu_free_responses`)."""
        return fmu_free_responses(controller, fmus, self)

    def point(self, controller: str, delay: float) -> RunPoint:
        """The run point of ``controller``'s free response at ``delay``."""
        return RunPoint(road="flat", controller=controller, delay=float(delay),
                        stop_time=self.stop_time, step=self.step,
                        parameters=dict(self.parameters).get(controller, ()),
                        plant_parameters=(*self.plant_parameters, ("x1_0", self.x1_0)))

    def problems(self, controllers) -> list[str]:
        """Every problem of the settings with these controllers, without any FMU."""
        problems = list(self.window.problems())
        if self.x1_0 == 0 or not math.isfinite(self.x1_0):
            problems.append(f"The release x1(0) must be a finite displacement other than 0 m, "
                            f"got {self.x1_0!r}.")
        if "x1_0" in dict(self.plant_parameters):
            problems.append("x1_0 is the release (--x1-0), not one of the other plant "
                            "parameters.")
        problems += run_problems(self, controllers, lambda c: self.point(
            c, self.grid[0] if self.grid else 0.0).problems())
        return list(dict.fromkeys(problems))


def run_problems(settings, controllers, controller_problems) -> list[str]:
    """The problems of the runs that the quarter car's and the vehicle's margin settings
    share: a fit window that starts after the stop time, and each controller (passive has
    no margin; ``controller_problems(c)`` those of the others' runs)."""
    problems = []
    if settings.window.start >= settings.stop_time:
        problems.append(f"The fit window's start {settings.window.start!r} s must lie before "
                        f"the stop time {settings.stop_time!r} s.")
    for c in controllers:
        if c == "passive":
            problems.append("The passive controller has no loop through the delay, so no "
                            "delay margin; leave it out.")
            continue
        problems += controller_problems(c)
    return problems


def fmu_free_responses(controller: str, fmus: dict, settings: MarginSettings):
    """The run callable of ``controller`` through ``fmus``: its free responses, in this
    process, one run after the other."""
    def run_delays(delays):
        out = []
        for delay in delays:
            result = run_point(settings.point(controller, delay), fmus, controller_outputs=[])
            out.append(FreeResponse(result.time, {s: result.signals[s] for s in SIGNALS},
                                    bool(result.diverged)))
        return out
    return run_delays


def controller_margin(task) -> tuple[str, DelayMargin]:
    """One controller's margin (a process pool's task: ``(controller, fmus, settings)``;
    ``settings`` give the run callable: :class:`MarginSettings` the quarter car's,
    :class:`cosim.study.vehicle_margin_runs.VehicleMarginSettings` the vehicle's)."""
    controller, fmus, settings = task
    return controller, delay_margin(settings.run_callable(controller, fmus),
                                    settings.grid, window=settings.window,
                                    tolerance=settings.tolerance,
                                    max_rounds=settings.max_rounds)


def margins(controllers, fmus: dict, settings, workers: int = 1,
            on_done=None) -> dict[str, DelayMargin]:
    """The free-response margin of every controller, ``workers`` controllers at a time."""
    problems = settings.problems(controllers)
    if problems:
        raise ConfigurationError(" ".join(problems))
    fmus = {k: str(v) for k, v in fmus.items()}
    tasks = [(c, fmus, settings) for c in controllers]
    return dict(map_in_processes(controller_margin, tasks, max(1, min(workers, len(tasks))),
                                 on_done=on_done))


def margin_rows(results: dict[str, DelayMargin]) -> list[dict]:
    """One row per run: controller, delay, rate, the fit and whether bisection ran it."""
    rows = []
    for c, m in results.items():
        for p in m.points:
            row = {"controller": c, "delay_ms": p.delay * 1e3, "decay_rate": p.rate,
                   "stable": p.stable, "diverged": p.diverged, "bisection": p.bisection}
            for name, fit in p.fits.items():
                row.update({f"{name}_rate": fit.rate, f"{name}_peaks": fit.points,
                            f"{name}_fit_from": fit.first, f"{name}_fit_to": fit.last,
                            f"{name}_fit_residual": fit.residual,
                            f"{name}_note": fit.message})
            rows.append(row)
    return rows


def summary(results: dict[str, DelayMargin]) -> dict:
    """The margin of every controller, its bracket, and ``[delay_ms, rate, stable]`` on the
    grid (a rate of +-inf, null in JSON: diverged without a rate / decayed before the
    window)."""
    return {c: {"margin_ms": None if m.margin is None else m.margin * 1e3,
                "bracket_ms": [None if d is None else d * 1e3 for d in m.bracket],
                "message": m.message,
                "grid_rates": [[p.delay * 1e3, p.rate, p.stable] for p in m.points
                               if not p.bisection]}
            for c, m in results.items()}


def margin_text(c: str, m: DelayMargin) -> str:
    """One line: the margin of ``c`` and what brackets it."""
    if m.margin is None:
        return f"{c}: {m.message}"
    lo, hi = m.bracket
    rate = {p.delay: p.rate for p in m.points}
    return (f"{c}: delay margin {m.margin * 1e3:.2f} ms (decay rate {rate[lo]:+.4f} 1/s at "
            f"{lo * 1e3:.3f} ms, {rate[hi]:+.4f} 1/s at {hi * 1e3:.3f} ms)"
            + (f"; {m.message}" if m.message else ""))


def write_margins(out: Path, results: dict[str, DelayMargin], settings: MarginSettings,
                  elapsed: float) -> dict:
    """``OUT/delay_margin.csv`` (every run) and ``OUT/delay_margin.json`` (the margins);
    return the JSON's content."""
    out.mkdir(parents=True, exist_ok=True)
    rows = margin_rows(results)
    with (out / "delay_margin.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, list(rows[0]) if rows else ["controller"])
        writer.writeheader()
        writer.writerows(rows)
    content = {"settings": {"grid_ms": [d * 1e3 for d in settings.grid],
                            "tolerance_ms": settings.tolerance * 1e3,
                            "stop_time": settings.stop_time, **settings.recorded(),
                            "step": settings.step, "signals": list(settings.signals),
                            "fit_window": {"start": settings.window.start,
                                           "end": settings.window.end,
                                           "floor": settings.window.floor,
                                           "min_peaks": settings.window.min_peaks},
                            "parameters": {c: dict(p) for c, p in settings.parameters}},
               "elapsed_s": elapsed, "margins": summary(results)}
    (out / "delay_margin.json").write_text(json.dumps(json_ready(content), indent=2) + "\n")
    return content


def run_delay_margins(out: str | Path, controllers, fmus: dict,
                      settings: MarginSettings | None = None, workers: int = 1,
                      on_done=None) -> dict:
    """Measure and write the margins (:func:`margins`, :func:`write_margins`)."""
    settings = settings or MarginSettings()
    start = _time.perf_counter()
    results = margins(controllers, fmus, settings, workers, on_done)
    content = write_margins(Path(out), results, settings, _time.perf_counter() - start)
    content["lines"] = [margin_text(c, m) for c, m in results.items()]
    return content
