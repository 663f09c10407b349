"""Running the vehicle comfort study and writing its files: :func:`run_vehicle_comfort`
(``OUT/report.md``, ``OUT/summary.csv``, ``OUT/runs.csv``, ``OUT/comfort.json``,
``OUT/figures/vehicle_comfort.png``: :func:`cosim.study.figures.vehicle_comfort`).

``summary.csv`` has one row per model (``quarter``, ``vehicle``), controller and condition,
with the mean, standard deviation, minimum and maximum over the seeds of every metric of
either model (empty where the model has no such metric); ``runs.csv`` one row per run.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict
from pathlib import Path

from cosim.engine.results import json_ready
from cosim.study import figures
from cosim.study.comfort import RULE, Cell, table_rows
from cosim.study.runner import StudyRun, execute_keeping_done
from cosim.study.vehicle_comfort import (
    COLUMNS,
    COMFORT,
    MODELS,
    VehicleComfortSettings,
    run_metrics,
    summarise,
    vehicle_comfort_runs,
)
from cosim.study.vehicle_verdicts import RANKING_RULE, verdicts

#: Every metric of either model, in the order of the CSV files.
METRICS = tuple(dict.fromkeys(k for m in MODELS for k, _ in COLUMNS[m]))
STATS = ("mean", "std", "min", "max")
#: The figure's file name in ``OUT/figures``.
FIGURE = "vehicle_comfort.png"


def run_vehicle_comfort(out: str | Path, settings: VehicleComfortSettings, fmus: dict,
                        progress: bool = True) -> dict:
    """Run the study with the FMUs ``fmus`` (by model identifier: ``VehicleRidePlant``,
    ``QuarterCarPlant`` and the controllers') and write its files; return the summary.
    Ctrl-C writes ``OUT/runs.csv`` of the runs done and raises
    :class:`cosim.interrupts.Interrupted`."""
    out = Path(out)
    started = time.perf_counter()
    runs = vehicle_comfort_runs(settings)
    outcomes = execute_keeping_done(runs, fmus, settings.workers, progress, "vehicle comfort",
                                    out, _write_runs)
    cells = summarise(outcomes, settings)
    found = verdicts(cells, settings)
    elapsed = time.perf_counter() - started
    figure = figures.vehicle_comfort(cells["vehicle"], out / "figures" / FIGURE)
    _write_runs(out / "runs.csv", runs, outcomes)
    _write_summary(out / "summary.csv", cells)
    summary = {"settings": asdict(settings), "runs": len(runs), "elapsed_s": elapsed,
               "ranking": found["ranking"], "verdicts": found["controllers"],
               "cells": {m: [{"controller": c.controller, "road": c.road_class,
                              "speed": c.speed, "runs": c.runs, "usable": c.usable,
                              "stats": c.stats} for c in cells[m]] for m in cells}}
    (out / "comfort.json").write_text(json.dumps(json_ready(summary), indent=2) + "\n")
    (out / "report.md").write_text("\n".join(markdown(
        cells, found, settings, str(figure.relative_to(out)), len(runs), elapsed)))
    return summary


def markdown(cells: dict[str, list[Cell]], found: dict, settings: VehicleComfortSettings,
             figure: str, runs: int, elapsed: float) -> list[str]:
    """The report: set-up, verdicts, the figure (its path ``figure``, relative to the
    report), the vehicle's table, the quarter car's."""
    seeds = ", ".join(str(s) for s in settings.seeds)
    lines = [
        "# Comfort on the full vehicle, one controller per corner", "",
        (f"`cosim comfort --vehicle full`: {runs} runs in {elapsed:.0f} s. The full vehicle "
         f"(`VehicleRidePlant`, the same controller at each corner) and the quarter car, "
         f"both from rest, τ = {settings.delay * 1e3:g} ms, on ISO 8608 classes "
         f"{', '.join(settings.classes)} at {', '.join(f'{v:g}' for v in settings.speeds)} "
         f"m/s for {settings.stop_time:g} s, seeds {seeds} (the vehicle's right track "
         f"coherent with its left one, the quarter car's road), and for "
         f"{settings.event_stop_time:g} s at {settings.event_speed:g} m/s over the Belgian "
         f"block (last height held after its 10 m) and the single bump, taken by the left "
         f"wheels only in the vehicle (`bump-left`). The quarter car's ranking is computed "
         f"in this study, from its own runs on the same roads. Means over the seeds ± "
         f"standard deviation (n/a with one seed); a diverged run is left out and counted."),
        "", "## Verdicts", "",
        f"Ranking: {RANKING_RULE}. Below passive: {RULE}.", "",
        f"- {found['ranking']['statement']}"]
    lines += [f"- {v['statement']}" for v in found["controllers"]]
    lines += ["", f"![The vehicle's a_w,z, a_v, pitch and roll over passive's, per road and "
              f"speed]({figure})"]
    for model, title in (("vehicle", "The vehicle"), ("quarter", "The quarter car")):
        columns = COLUMNS[model]
        lines += ["", f"## {title}", "",
                  "| road | speed (m/s) | controller | " + " | ".join(h for _, h in columns)
                  + " | runs used | comfort vs passive, paired |",
                  "|" + "---|" * (len(columns) + 5)]
        lines += table_rows(cells[model], columns, COMFORT[model])
    return lines + [""]


def _parts(run: StudyRun) -> tuple[str, str]:
    """``(model, controller)`` of a run's key."""
    model, controller = run.key.split("/")[:2]
    return model, controller


def _write_runs(path: Path, runs: list[StudyRun], outcomes: dict) -> None:
    status = ("diverged", "success", "message")
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["run", "model", "controller", "road", "speed", "seed", *METRICS,
                         *status])
        for run in runs:
            model, controller = _parts(run)
            m = run_metrics(model, outcomes[run.key].metrics)
            writer.writerow([run.key, model, controller, run.point.road, run.point.speed,
                             run.point.seed, *(m.get(k, "") for k in METRICS),
                             *(m[k] for k in status)])


def _write_summary(path: Path, cells: dict[str, list[Cell]]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["model", "controller", "road", "speed", "runs", "usable",
                         *(f"{k}_{s}" for k in METRICS for s in STATS)])
        for model in MODELS:
            for c in cells[model]:
                writer.writerow([model, c.controller, c.road_class, c.speed, c.runs, c.usable,
                                 *(c.stats[k][s] if k in c.stats else "" for k in METRICS
                                   for s in STATS)])
