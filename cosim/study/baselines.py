"""The baselines on the paper's set-up: a table of ``cosim reproduce`` (not in the paper).

The reference controllers engineers compare an active suspension with -- skyhook,
groundhook, their hybrid, and full-state LQR with and without a state predictor over the
input delay (the ``BaselineController`` FMU, :mod:`fmu_baseline`) -- run on the paper's
two roads exactly as the paper's runs (:mod:`cosim.study.reproduce`: 1 ms step,
x1(0) = 0.06 m, 12.5 m/s, tau = 40 ms, each controller's nominal delay the actual one),
next to the passive car and the paper's controller (``ft``, the paper's gains per road)
from the same reproduction. Every statement under the table is computed from the runs.
"""

from __future__ import annotations

from cosim.defaults import DELAY, Z_MAX
from cosim.engine.controllers import BASELINES
from cosim.engine.point import RunPoint
from cosim.study.keys import run_key
from cosim.study.report import REL_TOL, cell
from cosim.study.runner import StudyRun

#: The rows of the table, per road: the reproduction's passive and ft runs, then the
#: baselines.
TABLE = ("passive", "ft", *BASELINES)
#: The table's columns (metrics of :mod:`cosim.metrics`).
COLUMNS = ("body_displacement_rms", "body_acceleration_rms", "body_acceleration_wk_rms", "vdv",
           "suspension_stroke_peak", "tire_load_ratio_peak", "actuator_force_rms",
           "actuator_force_peak")
HEADINGS = ("x1 RMS (m)", "acc. RMS (m/s²)", "a_w (m/s²)", "VDV (m/s^1.75)", "stroke peak (m)",
            "tire-load peak", "force RMS (N)", "force peak (N)")


def baseline_runs(settings, roads: dict) -> list[StudyRun]:
    """The baseline runs on every road of ``roads`` (:data:`cosim.study.reproduce.ROADS`)."""
    return [StudyRun(key=run_key(road, c), point=RunPoint(
        road=spec["road"], controller=c, delay=DELAY, stop_time=settings.stop_time))
        for road, spec in roads.items() for c in BASELINES]


def _stable(metrics: dict) -> bool:
    return metrics["success"] and not metrics["diverged"]


def baseline_section(outcomes: dict, roads: dict) -> dict:
    """The table (rows of metrics), the computed statements and their Markdown."""
    rows, statements = [], []
    for road, spec in roads.items():
        m = {c: outcomes[run_key(road, c)].metrics for c in TABLE}
        for c in TABLE:
            rows.append({"road": road, "controller": c, "diverged": m[c]["diverged"],
                         **{k: m[c][k] for k in COLUMNS}})
        passive_aw = m["passive"]["body_acceleration_wk_rms"]
        better = [f"{c} ({m[c]['body_acceleration_wk_rms']:.3g})" for c in TABLE[1:]
                  if _stable(m[c]) and m[c]["body_acceleration_wk_rms"]
                  < passive_aw * (1.0 - REL_TOL)]
        diverged = [f"{c} (at {m[c]['diverged_time']:.3g} s)" for c in TABLE if m[c]["diverged"]]
        lqr, nopredict = m["lqr"], m["lqr-nopredict"]
        within = [c for c in TABLE if _stable(m[c]) and m[c]["suspension_stroke_peak"] < Z_MAX
                  and m[c]["tire_load_ratio_peak"] < 1.0]
        statements.append(
            f"{spec['label']}: a_w below passive ({passive_aw:.3g} m/s²) by more than "
            f"{REL_TOL:.0%}: {', '.join(better) or 'none'}; diverged: "
            f"{', '.join(diverged) or 'none'}; PR2 and PR3 kept by "
            f"{', '.join(within) or 'none'}. The predictor changes the LQR's a_w from "
            f"{nopredict['body_acceleration_wk_rms']:.3g} to {lqr['body_acceleration_wk_rms']:.3g} "
            f"m/s² and its x1 RMS from {nopredict['body_displacement_rms']:.3g} to "
            f"{lqr['body_displacement_rms']:.3g} m; ft: a_w "
            f"{m['ft']['body_acceleration_wk_rms']:.3g} m/s², x1 RMS "
            f"{m['ft']['body_displacement_rms']:.3g} m.")
    lines = ["## Baselines (not in the paper)", "",
             "The controllers engineers compare an active suspension with, as FMUs "
             "(`fmu_baseline/README.md` has their laws and how the gains were chosen), on the "
             "same runs as the paper's table (τ = 40 ms, x1(0) = 0.06 m); skyhook, groundhook "
             "and hybrid act on the measured state, `lqr` on the state predicted over the "
             "delay, `lqr-nopredict` on the measured one.", "",
             "| road | controller | " + " | ".join(HEADINGS) + " | diverged |",
             "|" + "---|" * (len(HEADINGS) + 3)]
    lines += [f"| {r['road']} | {r['controller']} | " + " | ".join(cell(r[k]) for k in COLUMNS)
              + f" | {r['diverged']} |" for r in rows]
    lines += ["", *(f"- {s}" for s in statements), ""]
    return {"rows": rows, "statements": statements, "markdown": lines}
