"""Comfort and road holding from rest: the controllers on ISO 8608 roads, as a suspension
engineer compares them (``cosim comfort``; not in the paper).

Every run starts at rest (plant ``x1_0 = 0``, so no initial displacement dominates the
metrics as in the paper's set-up), on an ISO 8608 road of class B, C or D at 10, 20 and
30 m/s, for 30 s, with τ = 40 ms and every controller's nominal delay the actual one, for
several seeds of the road. The controllers: passive, skyhook, hybrid, LQR with and without
its predictor (the ``BaselineController`` FMU with the gains of ``fmu_baseline/
README.md``), the paper's controller with its section IV values (``ft``, the FMU's
defaults) and, when a parameter set is given, the paper's controller with tuned gains
(``ft-tuned``, e.g. ``examples/ft_tuned.ssv`` from ``cosim tune``). Groundhook is left
out: it diverges at τ = 40 ms (the reproduction's baseline table).

Per controller and condition (class, speed): the mean and the spread (standard deviation,
minimum, maximum) over the seeds of a_w (ISO 2631-1 W_k), VDV, x1 RMS, the stroke peak
against z_max, the tire-load ratio peak and the share of samples at or over 1, the force
RMS and peak. A diverged or failed run is counted and left out of the means. The verdicts
are computed: for each controller, in how many conditions its a_w is below passive's, and
what that costs (stroke, tire load, force). "Below" is decided seed by seed, since each
seed's road is the same for every controller: a one-sided paired t-test over the seeds
with p < 0.05, and a mean lower by more than 1 % (:mod:`cosim.study.paired`); with one seed
there is no spread and no verdict.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cosim.build.fmus import build_fmu
from cosim.defaults import DELAY, Z_MAX
from cosim.engine.point import POINT_FMUS, RunPoint
from cosim.engine.results import json_ready
from cosim.study import figures
from cosim.study.paired import ALPHA, PairedComparison, paired_comparison
from cosim.study.report import REL_TOL, cell
from cosim.study.runner import StudyRun, execute_keeping_done

#: The controllers of the study, in the order of its tables ("ft-tuned" joins when given).
CONTROLLERS = ("passive", "skyhook", "hybrid", "lqr", "lqr-nopredict", "ft")
#: Name of the paper's controller with tuned gains.
TUNED = "ft-tuned"
#: The metrics of the table: (metric, heading).
COLUMNS = (("body_acceleration_wk_rms", "a_w (m/s²)"), ("vdv", "VDV (m/s^1.75)"),
           ("body_displacement_rms", "x1 RMS (m)"), ("suspension_stroke_peak", "stroke peak (m)"),
           ("tire_load_ratio_peak", "tire-load peak"),
           ("tire_load_ratio_time_over_1", "share of samples tire-load ≥ 1"),
           ("actuator_force_rms", "force RMS (N)"), ("actuator_force_peak", "force peak (N)"))


@dataclass(frozen=True)
class ComfortSettings:
    """What the study runs (defaults: the issue's set-up)."""

    classes: tuple[str, ...] = ("B", "C", "D")
    speeds: tuple[float, ...] = (10.0, 20.0, 30.0)
    seeds: tuple[int, ...] = (0, 1, 2)
    stop_time: float = 30.0
    delay: float = DELAY
    tuned: tuple[tuple[str, object], ...] = ()
    """Controller parameters of ``ft-tuned`` (empty: the study runs without it)."""
    workers: int | None = None

    @classmethod
    def quick(cls, tuned: tuple = ()) -> ComfortSettings:
        """A short version for tests: one class, one speed, two seeds, 5 s."""
        return cls(classes=("C",), speeds=(20.0,), seeds=(0, 1), stop_time=5.0, tuned=tuned)

    @property
    def controllers(self) -> tuple[str, ...]:
        return CONTROLLERS + ((TUNED,) if self.tuned else ())


def condition_key(road_class: str, speed: float) -> str:
    return f"{road_class}@{speed:g}"


def run_key(controller: str, road_class: str, speed: float, seed: int) -> str:
    """``lqr/C@20/s1``."""
    return f"{controller}/{condition_key(road_class, speed)}/s{seed}"


def comfort_runs(settings: ComfortSettings) -> list[StudyRun]:
    """Every run of the study (metrics only; no signals are kept)."""
    runs = []
    for road_class in settings.classes:
        for speed in settings.speeds:
            for seed in settings.seeds:
                for name in settings.controllers:
                    controller, parameters = ((("ft", settings.tuned)) if name == TUNED
                                              else (name, ()))
                    point = RunPoint(road=f"iso8608-{road_class}", controller=controller,
                                     delay=settings.delay, speed=speed, seed=seed,
                                     stop_time=settings.stop_time, parameters=parameters,
                                     plant_parameters=(("x1_0", 0.0),))
                    runs.append(StudyRun(run_key(name, road_class, speed, seed), point,
                                         keep_signals=False))
    return runs


@dataclass
class Cell:
    """One controller in one condition: the statistics of each metric over the seeds."""

    controller: str
    road_class: str
    speed: float
    runs: int
    usable: int
    """Runs that neither diverged nor failed (the statistics are over these)."""
    stats: dict[str, dict[str, float]] = field(default_factory=dict)
    """``{metric: {"mean", "std", "min", "max"}}`` (``std`` NaN with fewer than 2 runs)."""
    seed_values: dict[str, dict[int, float]] = field(default_factory=dict)
    """``{metric: {seed: value}}`` of the usable runs (for the paired comparison)."""

    def mean(self, metric: str) -> float:
        return self.stats[metric]["mean"]


def _statistics(values: list[float]) -> dict[str, float]:
    x = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return {"mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    return {"mean": float(x.mean()), "std": float(x.std(ddof=1)) if x.size > 1 else math.nan,
            "min": float(x.min()), "max": float(x.max())}


def summarise(outcomes: dict, settings: ComfortSettings) -> list[Cell]:
    """The cells of the study, in table order (condition, then controller)."""
    cells = []
    for road_class in settings.classes:
        for speed in settings.speeds:
            for name in settings.controllers:
                metrics = {s: outcomes[run_key(name, road_class, speed, s)].metrics
                           for s in settings.seeds}
                usable = {s: m for s, m in metrics.items() if m["success"] and not m["diverged"]}
                cells.append(Cell(name, road_class, speed, len(metrics), len(usable),
                                  {k: _statistics([m[k] for m in usable.values()])
                                   for k, _ in COLUMNS},
                                  {k: {s: m[k] for s, m in usable.items()} for k, _ in COLUMNS}))
    return cells


#: The comfort metric of the verdicts.
COMFORT = "body_acceleration_wk_rms"


def compare_with_passive(cell: Cell, passive: Cell, metric: str = COMFORT) -> PairedComparison:
    """``cell`` against passive in the same condition, paired seed by seed
    (:func:`cosim.study.paired.paired_comparison`)."""
    return paired_comparison(cell.seed_values.get(metric, {}), passive.seed_values.get(metric, {}),
                             failed=cell.runs - cell.usable, rel_tol=REL_TOL)


#: How the verdicts decide "below passive" (the report and the command print it).
RULE = (f"a_w below passive: a one-sided paired t-test over the seeds (each seed's road is "
        f"the same for every controller) gives p < {ALPHA:g}, the mean is lower by more than "
        f"{REL_TOL:.0%}, and no run of the controller diverged or failed; with fewer than two "
        f"seeds there is no verdict")


def _judgement(name: str, better: list[str], tests: dict[str, PairedComparison],
               n_conditions: int) -> str:
    """The first part of a controller's statement: where it beats passive, with p."""
    judged = [k for k, t in tests.items() if t.judged]
    if not judged:
        reasons = sorted({t.reason for t in tests.values()})
        return f"{name}: {'; '.join(reasons)}"
    out = (f"{name}: a_w below passive (paired over the seeds, p < {ALPHA:g}, by more than "
           f"{REL_TOL:.0%}) in {len(better)} of {n_conditions} conditions")
    if better:
        out += " (" + ", ".join(f"{k} p = {tests[k].p_value:.2g}" for k in better) + ")"
    unjudged = [k for k in tests if k not in judged]
    if unjudged:
        out += f"; not judged in {', '.join(unjudged)} (fewer than two seeds ran)"
    return out


def verdicts(cells: list[Cell], settings: ComfortSettings) -> list[dict]:
    """Per controller: the conditions where it beats passive on comfort (:data:`RULE`), with
    the paired comparison of each condition, and the cost."""
    by = {(c.controller, c.road_class, c.speed): c for c in cells}
    conditions = [(k, v) for k in settings.classes for v in settings.speeds]
    passive_violations = [condition_key(k, v) for k, v in conditions if _violates(by[
        ("passive", k, v)])]
    out = [{"controller": "passive", "pr_violated_in": passive_violations,
            "statement": f"passive (the reference): PR2 or PR3 violated in "
                         f"{', '.join(passive_violations) or 'no condition'}."}]
    for name in settings.controllers[1:]:
        better, ratios, tests = [], [], {}
        costs = {"suspension_stroke_peak": [], "tire_load_ratio_peak": [],
                 "body_displacement_rms": []}
        diverged, violations = 0, []
        for road_class, speed in conditions:
            key = condition_key(road_class, speed)
            cell, passive = by[(name, road_class, speed)], by[("passive", road_class, speed)]
            diverged += cell.runs - cell.usable
            ratios.append(cell.mean(COMFORT) / passive.mean(COMFORT))
            for metric, ratio in costs.items():
                ratio.append(cell.mean(metric) / passive.mean(metric))
            tests[key] = compare_with_passive(cell, passive)
            if tests[key].better:
                better.append(key)
            if _violates(cell):
                violations.append(key)
        finite = [r for r in ratios if math.isfinite(r)]
        mean_cost = {k: float(np.nanmean(v)) for k, v in costs.items()}
        out.append({
            "controller": name, "conditions": len(conditions), "beats_passive": better,
            "paired": {k: {"seeds": t.seeds, "relative_difference": t.relative_difference,
                           "p_value": t.p_value, "better": t.better, "reason": t.reason}
                       for k, t in tests.items()},
            "a_w_ratio_min": min(finite, default=math.nan),
            "a_w_ratio_max": max(finite, default=math.nan),
            "stroke_ratio_mean": mean_cost["suspension_stroke_peak"],
            "tire_load_ratio_mean": mean_cost["tire_load_ratio_peak"],
            "x1_rms_ratio_mean": mean_cost["body_displacement_rms"],
            "runs_diverged": diverged, "pr_violated_in": violations,
            "statement": (
                f"{_judgement(name, better, tests, len(conditions))}; a_w / passive from "
                f"{cell_ratio(min(finite, default=math.nan))} to "
                f"{cell_ratio(max(finite, default=math.nan))}; stroke peak "
                f"{cell_ratio(mean_cost['suspension_stroke_peak'])} and "
                f"tire-load peak {cell_ratio(mean_cost['tire_load_ratio_peak'])}"
                f" x passive on average (x1 RMS "
                f"{cell_ratio(mean_cost['body_displacement_rms'])} x); PR2 or "
                f"PR3 violated in "
                f"{', '.join(violations) if violations else 'no condition'}; "
                f"{diverged} run(s) diverged or failed.")})
    return out


def _violates(cell: Cell) -> bool:
    """A seed's run broke PR2 (tire-load ratio >= 1) or PR3 (stroke >= z_max)."""
    return (cell.stats["suspension_stroke_peak"]["max"] >= Z_MAX
            or cell.stats["tire_load_ratio_peak"]["max"] >= 1.0)


def cell_ratio(x: float) -> str:
    return "–" if not math.isfinite(x) else f"{x:.3g}"


def markdown(cells: list[Cell], found: list[dict], settings: ComfortSettings,
             figure: str, runs: int, elapsed: float) -> list[str]:
    """The section of the report: set-up, verdicts, the table."""
    seeds = ", ".join(str(s) for s in settings.seeds)
    lines = ["# Comfort and road holding from rest", "",
             (f"ISO 8608 classes {', '.join(settings.classes)} at "
             f"{', '.join(f'{v:g}' for v in settings.speeds)} m/s, {settings.stop_time:g} s "
             f"from rest (x1(0) = 0), τ = {settings.delay * 1e3:g} ms, seeds {seeds}; "
             f"{runs} runs in {elapsed:.0f} s (`cosim comfort`). Means over the seeds ± "
             "standard deviation (n/a with one seed); a run that diverged is left out and "
             "counted."), "",
             "## Verdicts", "",
             (f"The rule: {RULE}. The last column of the table gives, per condition, the mean "
             "a_w against passive's and the one-sided p-value of the paired differences "
             "(`cosim/study/paired.py`)."), ""]
    lines += [f"- {v['statement']}" for v in found]
    lines += ["", f"![a_w against tire load and stroke]({figure})", "",
              "## Table", "",
              "| class | speed (m/s) | controller | " +
              " | ".join(h for _, h in COLUMNS) + " | runs used | a_w vs passive, paired |",
              "|" + "---|" * (len(COLUMNS) + 5)]
    return lines + table_rows(cells, COLUMNS) + [""]


def table_rows(cells: list[Cell], columns, metric: str = COMFORT) -> list[str]:
    """The rows of a report's table, one per cell: its condition and controller, the mean ±
    spread of each of ``columns`` (``(metric, heading)``), the runs used, and ``metric``
    against passive's in the same condition, paired (the quarter car's and the vehicle's)."""
    by = {(c.controller, c.road_class, c.speed): c for c in cells}
    rows = []
    for c in cells:
        values = " | ".join(f"{cell(c.stats[k]['mean'])} ± {_spread(c.stats[k]['std'])}"
                            for k, _ in columns)
        paired = ("–" if c.controller == "passive" else compare_with_passive(
            c, by[("passive", c.road_class, c.speed)], metric).text())
        rows.append(f"| {c.road_class} | {c.speed:g} | {c.controller} | {values} | "
                    f"{c.usable}/{c.runs} | {paired} |")
    return rows


def _spread(std: float) -> str:
    """The standard deviation over the seeds; "n/a" where fewer than two runs give one."""
    return "n/a" if not math.isfinite(std) else cell(std)


def run_comfort(out: str | Path = "comfort", settings: ComfortSettings | None = None,
                fmu_dir: str | Path | None = None, progress: bool = True,
                fmus: dict | None = None) -> dict:
    """Run the study and write ``OUT/report.md``, ``OUT/runs.csv`` (one row per run),
    ``OUT/summary.csv`` (one row per controller and condition), ``OUT/comfort.json`` and
    ``OUT/figures/comfort_pareto.png``; return the summary. The FMUs: ``fmus`` (prebuilt,
    by model identifier), or built into ``fmu_dir`` (default ``OUT/fmus``). Ctrl-C writes
    ``OUT/runs.csv`` of the runs done and raises :class:`cosim.interrupts.Interrupted`."""
    settings = settings or ComfortSettings()
    out = Path(out)
    started = time.perf_counter()
    if fmus is None:
        folder = Path(fmu_dir) if fmu_dir else out / "fmus"
        fmus = {name: build_fmu(name, folder) for name in POINT_FMUS}
    runs = comfort_runs(settings)
    outcomes = execute_keeping_done(runs, fmus, settings.workers, progress, "comfort", out,
                                    _write_runs)
    cells = summarise(outcomes, settings)
    found = verdicts(cells, settings)
    elapsed = time.perf_counter() - started
    figure = figures.comfort_pareto(cells, Z_MAX, out / "figures" / "comfort_pareto.png")
    _write_runs(out / "runs.csv", runs, outcomes)
    _write_summary(out / "summary.csv", cells)
    summary = {"settings": asdict(settings), "runs": len(runs), "elapsed_s": elapsed,
               "verdicts": found,
               "cells": [{"controller": c.controller, "road_class": c.road_class,
                          "speed": c.speed, "runs": c.runs, "usable": c.usable,
                          "stats": c.stats} for c in cells]}
    (out / "comfort.json").write_text(json.dumps(json_ready(summary), indent=2) + "\n")
    lines = markdown(cells, found, settings, str(figure.relative_to(out)), len(runs), elapsed)
    (out / "report.md").write_text("\n".join(lines))
    return summary


def _write_runs(path: Path, runs: list[StudyRun], outcomes: dict) -> None:
    metrics = [k for k, _ in COLUMNS] + ["diverged", "success", "message"]
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["run", "controller", "road", "speed", "seed", *metrics])
        for run in runs:
            m = outcomes[run.key].metrics
            writer.writerow([run.key, run.key.split("/")[0], run.point.road, run.point.speed,
                             run.point.seed, *(m[k] for k in metrics)])


def _write_summary(path: Path, cells: list[Cell]) -> None:
    stats = ("mean", "std", "min", "max")
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["controller", "road_class", "speed", "runs", "usable",
                         *(f"{k}_{s}" for k, _ in COLUMNS for s in stats)])
        for c in cells:
            writer.writerow([c.controller, c.road_class, c.speed, c.runs, c.usable,
                             *(c.stats[k][s] for k, _ in COLUMNS for s in stats)])
