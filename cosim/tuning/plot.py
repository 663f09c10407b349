"""``pareto.png``: the tuning in its objective space.

Every trial (grey: infeasible, blue: feasible), the Pareto front of the feasible ones (red,
joined in order of the first objective), and the references on the same scenario (passive,
the untuned controller, skyhook, LQR), each labelled, in its controller's colour and
marker (:mod:`cosim.study.palette`), with a cross through an infeasible one. Axes are
logarithmic and span the feasible trials and the references (an infeasible trial can be
orders of magnitude off; the legend counts those outside). With one
objective the y axis is the trial number; with more than two, the first two are drawn.
"""

from __future__ import annotations

import math
from pathlib import Path

from cosim.metrics import metric_label
from cosim.study.figures import plain_ticks
from cosim.study.palette import look
from cosim.tuning.search import TuningResult

__all__ = ["plot_pareto"]

#: Factor of room around the feasible trials and references on the log axes.
AXIS_MARGIN = 1.15
#: Marker and edge colour of a reference the controller palette does not know.
OTHER_REFERENCE = ("s", "black")


def _finite(*values) -> bool:
    return all(math.isfinite(v) and v > 0 for v in values)


def plot_pareto(result: TuningResult, path: str | Path) -> Path:
    """Draw ``result`` in its objective space into ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objectives = list(result.setup.objectives)
    x_name = objectives[0]
    y_name = objectives[1] if len(objectives) > 1 else None

    def xy(evaluation, number):
        y = evaluation.value(y_name) if y_name else float(number + 1)
        return evaluation.value(x_name), y

    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    groups = {feasible: [p for p in (xy(t.evaluation, t.number) for t in result.trials
                                     if t.evaluation.feasible == feasible) if _finite(*p)]
              for feasible in (False, True)}
    references = [xy(ev, -1) if y_name else (ev.value(x_name), 0.5)
                  for ev in result.references.values()]
    # The axes span the feasible trials and the references: an infeasible trial can be
    # orders of magnitude off (a diverging run).
    shown = [p for p in groups[True] + references if _finite(*p)] or groups[False]
    box = None
    if shown:
        xs, ys = zip(*shown)
        box = ((min(xs) / AXIS_MARGIN, max(xs) * AXIS_MARGIN),
               (min(ys) / AXIS_MARGIN, max(ys) * AXIS_MARGIN) if y_name else None)
    outside = sum(1 for x, y in groups[False] if box and not (
        box[0][0] <= x <= box[0][1] and (box[1] is None or box[1][0] <= y <= box[1][1])))
    for feasible, style in ((False, dict(color="0.7", s=12, label="infeasible trials" + (
            f" ({outside} outside the axes)" if outside else ""))),
                            (True, dict(color="tab:blue", s=16, label="feasible trials"))):
        if groups[feasible]:
            ax.scatter(*zip(*groups[feasible]), **style, zorder=2)
    front = sorted((xy(t.evaluation, t.number) for t in result.pareto()), key=lambda p: p[0])
    if front:
        ax.plot(*zip(*front), "-o", color="tab:red", ms=5, lw=1.2, zorder=3,
                label=f"Pareto front ({len(front)})")
    for (label, evaluation), point in zip(result.references.items(), references):
        if not _finite(*point):
            continue
        text = label + ("" if evaluation.feasible else " (infeasible)")
        known = look(label.split(" (")[0])  # "ft (untuned)" is drawn as ft
        marker, colour = (known.marker, known.colour) if known else OTHER_REFERENCE
        ax.scatter(*point, marker=marker, s=70, facecolor="white", edgecolor=colour,
                   linewidths=1.6, zorder=4, label=text)
        if not evaluation.feasible:
            ax.scatter(*point, marker="x", s=70, color="black", zorder=5)
        ax.annotate(label, point, textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log" if y_name else "linear")
    for axis in (ax.xaxis, ax.yaxis) if y_name else (ax.xaxis,):
        plain_ticks(axis)
    if box:
        ax.set_xlim(*box[0])
        if box[1]:
            ax.set_ylim(*box[1])
    ax.set_xlabel(metric_label(x_name))
    ax.set_ylabel(metric_label(y_name) if y_name else "trial")
    scenario = result.setup.scenario
    ax.set_title(f"cosim tune {result.setup.controller}: {len(result.trials)} trials, "
                 f"{len(result.feasible)} feasible\n{scenario.road} at {scenario.speed:g} m/s, "
                 f"{scenario.stop_time:g} s, tau = {scenario.delay * 1e3:g} ms, from rest",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
