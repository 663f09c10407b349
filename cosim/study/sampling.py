r"""``cosim reproduce``: how much the communication step matters (not in the paper).

The reproduction's headline metrics -- x1 RMS, force RMS, body-acceleration RMS,
tire-load-ratio peak, stroke peak -- for a few of its cases, each run at
:math:`h` = 2, 1 and 0.5 ms, everything else as in the reproduction. The loop is second
order in :math:`h` (the delayed force as a line over each step, the controller's
``integrator = "ab2"``; ``tests/engine/test_closed_loop_order.py``), so the
:math:`h \to 0` limit of a metric :math:`m` is estimated by Richardson extrapolation of the
two finest runs,

.. math::  m_0 \approx \frac{4\, m(h/2) - m(h)}{3}, \qquad h = 1\ \text{ms},

and each step's deviation from it is reported. The roads are sampled at the step (the
plant integrates the straight lines between the samples), so the deviations include the
road's own sampling, as every run at that step does. The RMS values are means over the
samples, both ends included (:mod:`cosim.metrics`): against the time average that adds a
term of first order in :math:`h` from the end points, visible in the x1 RMS, which starts
at x1(0) = 6 cm (about +0.1 % at 1 ms over 10 s).

The runs are keyed ``sampling/<case>@<h in ms>``, apart from the reproduction's own runs.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

from cosim.engine.point import RunPoint
from cosim.study.report import cell
from cosim.study.runner import StudyRun

#: The steps compared [s], coarsest first; the last two give the extrapolated limit.
STEPS = (0.002, 0.001, 0.0005)
#: The metrics of the table, with their labels and units.
HEADLINE = {"body_displacement_rms": "x1 RMS (m)", "actuator_force_rms": "force RMS (N)",
            "body_acceleration_rms": "acceleration RMS (m/s²)",
            "tire_load_ratio_peak": "tire-load ratio peak", "suspension_stroke_peak":
            "stroke peak (m)"}
#: Richardson's weights for a second-order error, from the two finest steps (ratio 2).
RICHARDSON = (4.0 / 3.0, -1.0 / 3.0)


def key(case: str, step: float) -> str:
    """The key of the run of ``case`` at ``step`` [s]."""
    return f"sampling/{case}@{step * 1e3:g}"


def runs(cases: dict[str, RunPoint]) -> list[StudyRun]:
    """Every case at every step of :data:`STEPS`."""
    return [StudyRun(key(case, h), dataclasses.replace(point, step=h))
            for case, point in cases.items() for h in STEPS]


def table(outcomes, cases) -> list[dict]:
    """One row per case and metric: the values at each step, the extrapolated limit and the
    deviations from it (relative; None where the limit is 0 or a run diverged)."""
    rows = []
    for case in cases:
        found = [outcomes[key(case, h)].metrics for h in STEPS]
        diverged = any(m["diverged"] for m in found)
        for name, label in HEADLINE.items():
            values = [m[name] for m in found]
            limit = None if diverged else RICHARDSON[0] * values[-1] + RICHARDSON[1] * values[-2]
            row = {"case": case, "metric": name, "label": label, "limit": limit}
            for h, v in zip(STEPS, values):
                row[f"h={h * 1e3:g}ms"] = v
                row[f"deviation h={h * 1e3:g}ms"] = (v / limit - 1.0) if limit else None
            rows.append(row)
    return rows


def write_csv(rows: list[dict], out: Path) -> Path:
    path = out / "sampling.csv"
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def _percent(v) -> str:
    return "–" if v is None else f"{100 * v:+.3f} %"


def report_lines(rows: list[dict]) -> list[str]:
    """The report's section: the table and the largest deviation at each step."""
    steps = [f"{h * 1e3:g}" for h in STEPS]
    lines = ["## Sampling sensitivity (not in the paper)", "",
             "How much the communication step h matters: the headline metrics of the cases "
             f"below at h = {', '.join(steps)} ms (everything else as above), the h → 0 limit "
             f"by Richardson extrapolation of the {steps[-2]} and {steps[-1]} ms runs (the loop "
             "is second order in h), and each step's deviation from it. Details and the "
             "convergence tests: `cosim/study/sampling.py`.", "",
             "| case | metric | " + " | ".join(f"h = {s} ms" for s in steps)
             + " | limit | " + " | ".join(f"{s} ms vs limit" for s in steps) + " |",
             "|" + "---|" * (3 + 2 * len(STEPS))]
    for r in rows:
        lines.append(f"| {r['case']} | {r['label']} | "
                     + " | ".join(cell(r[f"h={s}ms"]) for s in steps) + f" | {cell(r['limit'])} | "
                     + " | ".join(_percent(r[f"deviation h={s}ms"]) for s in steps) + " |")
    lines.append("")
    for s in steps:
        found = [abs(r[f"deviation h={s}ms"]) for r in rows
                 if r[f"deviation h={s}ms"] is not None]
        if found:
            lines.append(f"- at h = {s} ms every metric is within {100 * max(found):.3g} % of "
                         "its limit.")
    return lines + [""]
