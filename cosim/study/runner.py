"""The runs of a study, each a :class:`~cosim.engine.point.RunPoint` under a key, executed
in parallel processes; what every run keeps for the figures and tables.

Each worker process loads the FMUs from their files (pythonfmu FMUs share one
interpreter per process, so separate processes keep runs independent).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cosim.engine.controllers import SCALAR_DIAGNOSTICS
from cosim.engine.point import RunPoint, run_point
from cosim.engine.vehicle_point import VehiclePoint, run_vehicle_point
from cosim.interrupts import Interrupted, map_in_processes

#: Signals kept from every run for figures and tables.
KEPT_SIGNALS = ("body_displacement", "body_acceleration", "suspension_stroke", "tire_load_ratio",
                "actuator_force", "road_height", "W_norm", "lambda_min_H", "O_norm")


@dataclass(frozen=True)
class StudyRun:
    """One run of a study: its key (how the tables and figures find it) and its point."""

    key: str
    point: RunPoint | VehiclePoint
    """A quarter-car point, or a full-vehicle one (whose run keeps its metrics only)."""
    record_weights: bool = False
    keep_signals: bool = True
    """False: only the metrics are kept (the run streams nothing into memory)."""


@dataclass
class RunOutcome:
    run: StudyRun
    metrics: dict
    time: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    weights: np.ndarray | None = None
    """(n_samples, n_weights) FLS weights when recorded."""

    @property
    def point(self) -> RunPoint | VehiclePoint:
        return self.run.point


def execute(study_run: StudyRun, fmus: dict[str, str]) -> RunOutcome:
    """Run one study run in this process (used by the workers and for serial runs)."""
    if isinstance(study_run.point, VehiclePoint):
        return RunOutcome(study_run, run_vehicle_point(study_run.point, fmus), np.empty(0))
    if not study_run.keep_signals:
        result = run_point(study_run.point, fmus, controller_outputs=[], keep_in_memory=False)
        return RunOutcome(study_run, result.metrics, result.time)
    outputs = None if study_run.record_weights else SCALAR_DIAGNOSTICS
    result = run_point(study_run.point, fmus, controller_outputs=outputs)
    signals = {name: result.signals[name] for name in KEPT_SIGNALS if name in result.signals}
    weights = None
    if study_run.record_weights:
        names = [n for n in result.signals if n.startswith("W_hat[")]
        weights = np.column_stack([result.signals[n] for n in names]) if names else None
    return RunOutcome(study_run, result.metrics, result.time, signals, weights)


def _worker(args):
    study_run, fmus = args
    return execute(study_run, fmus)


def execute_all(runs: list[StudyRun], fmus: dict[str, Path], workers: int | None = None,
                progress: bool = True, description: str = "runs") -> dict[str, RunOutcome]:
    """Run every study run, ``workers`` at a time (default: the machine's cores). Ctrl-C
    raises :class:`cosim.interrupts.Interrupted` whose ``done`` holds the outcomes of the
    runs that completed, by key."""
    fmus = {k: str(v) for k, v in fmus.items()}
    workers = workers or os.cpu_count() or 1
    bar = tqdm(total=len(runs), desc=description, disable=not progress, unit="run")
    try:
        results = map_in_processes(_worker, [(study_run, fmus) for study_run in runs], workers,
                                   on_done=lambda _: bar.update(), was_interrupted=_interrupted)
    except Interrupted as exc:
        exc.done = {o.run.key: o for o in exc.done if o is not None}
        raise
    finally:
        bar.close()
    return {outcome.run.key: outcome for outcome in results}


def execute_keeping_done(runs: list[StudyRun], fmus: dict[str, Path], workers: int | None,
                         progress: bool, description: str, out: Path,
                         write_runs: Callable[[Path, list[StudyRun], dict], None]
                         ) -> dict[str, RunOutcome]:
    """:func:`execute_all` for a study that writes ``OUT/runs.csv``: on Ctrl-C,
    ``write_runs(OUT/runs.csv, the runs done, their outcomes)`` keeps what was computed
    before :class:`cosim.interrupts.Interrupted` is raised on."""
    try:
        return execute_all(runs, fmus, workers, progress, description)
    except Interrupted as exc:
        out.mkdir(parents=True, exist_ok=True)
        write_runs(out / "runs.csv", [r for r in runs if r.key in exc.done], exc.done)
        raise


def _interrupted(outcome: RunOutcome) -> bool:
    """A run that Ctrl-C stopped half-way (in this process)."""
    return str(outcome.metrics.get("message", "")).startswith("interrupted")
