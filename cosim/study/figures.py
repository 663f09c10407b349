"""Figures of the reproduction (the paper's Figs 4-10 and the added studies).

Every function takes run outcomes (:class:`cosim.study.runner.RunOutcome`) and writes
one PNG; axes carry units, limits are drawn where the paper draws them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.study.keys import run_key
from cosim.study.palette import LOOKS, line_style, marker_style

#: Line style per controller, the same in every figure (:mod:`cosim.study.palette`).
STYLE = {name: line_style(name) for name in LOOKS}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path, margins: dict | None = None) -> Path:
    """Write ``fig`` to ``path`` and close it. ``margins`` (``subplots_adjust``'s): fixed,
    and the figure drawn once; without, ``tight_layout`` draws it a second time to lay it
    out, which costs about half a second for a figure of many log axes."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if margins is None:
        fig.tight_layout()
    else:
        fig.subplots_adjust(**margins)
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def _finish_time_axes(fig, axes, path: Path) -> Path:
    """Time on the x axis, a grid and the legend on every axis; save the figure."""
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def _finite_ylim(ax, series, margin=0.1):
    values = np.concatenate([s[np.isfinite(s)] for s in series if np.any(np.isfinite(s))])
    if values.size:
        lo, hi = float(values.min()), float(values.max())
        pad = margin * max(hi - lo, 1e-9)
        ax.set_ylim(lo - pad, hi + pad)


def roads(outcomes: dict, road_labels: dict[str, str], path: Path) -> Path:
    """Fig. 4: the road profiles."""
    plt = _plt()
    fig, axes = plt.subplots(len(road_labels), 1, figsize=(8, 2.6 * len(road_labels)),
                             squeeze=False)
    for ax, (road, label) in zip(axes[:, 0], road_labels.items()):
        o = outcomes[run_key(road, "passive")]
        ax.plot(o.time, o.signals["road_height"] * 100, color="k", lw=0.9)
        ax.set_title(label)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("road height z_r (cm)")
        ax.grid(alpha=0.3)
    return _save(fig, path)


def compare(outcomes: dict, road_labels: dict[str, str], controllers, signal: str, ylabel: str,
            path: Path, scale: float = 1.0, title: str = "") -> Path:
    """Figs 5 and 6: one signal of several controllers, one panel per road."""
    plt = _plt()
    fig, axes = plt.subplots(len(road_labels), 1, figsize=(8, 2.8 * len(road_labels)),
                             squeeze=False)
    for ax, (road, label) in zip(axes[:, 0], road_labels.items()):
        series = []
        for c in controllers:
            o = outcomes[run_key(road, c)]
            y = o.signals[signal] * scale
            series.append(y)
            ax.plot(o.time, y, **STYLE[c])
        _finite_ylim(ax, series)
        ax.set_title(f"{title}{label}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def requirements(outcomes: dict, road: str, label: str, controllers, z_max: float,
                 path: Path) -> Path:
    """Fig. 7: tire-load ratio against 1 (PR2) and suspension stroke against z_max (PR3)."""
    plt = _plt()
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 5.6))
    for c in controllers:
        o = outcomes[run_key(road, c)]
        a.plot(o.time, o.signals["tire_load_ratio"], **STYLE[c])
        b.plot(o.time, o.signals["suspension_stroke"] * 100, **STYLE[c])
    a.axhline(1.0, color="k", ls="--", lw=1, label="limit (5): ratio = 1")
    b.axhline(z_max * 100, color="k", ls="--", lw=1, label=f"limit (6): ±z_max = ±{z_max:g} m")
    b.axhline(-z_max * 100, color="k", ls="--", lw=1)
    a.set_ylabel("|F_t + F_b| / ((m_s + m_u) g) (–)")
    b.set_ylabel("suspension stroke z_s − z_u (cm)")
    a.set_title(f"PR2 and PR3, {label}")
    return _finish_time_axes(fig, (a, b), path)


def weights(outcomes: dict, road: str, label: str, laws, path: Path) -> Path:
    """Fig. 8: the 64 FLS weights under each law."""
    plt = _plt()
    fig, axes = plt.subplots(len(laws), 1, figsize=(8, 2.8 * len(laws)), squeeze=False)
    for ax, law in zip(axes[:, 0], laws):
        o = outcomes[run_key(road, law)]
        if o.weights is not None:
            ax.plot(o.time[:-1], o.weights[:-1], lw=0.6)
        ax.set_title(f"FLS weights Ŵ, {STYLE[law]['label']}, {label}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("Ŵ_i (m/s³)")
        ax.grid(alpha=0.3)
    return _save(fig, path)


def delays(outcomes: dict, keys: list[tuple[str, str]], path: Path, title: str) -> Path:
    """Fig. 9: body displacement of several runs (label, key)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.4))
    cmap = plt.get_cmap("viridis")
    for i, (label, key) in enumerate(keys):
        o = outcomes[key]
        end = " (diverged)" if o.metrics["diverged"] else ""
        ax.plot(o.time, o.signals["body_displacement"] * 100, lw=1.0,
                color=cmap(i / max(1, len(keys) - 1)), label=label + end)
    ax.set_ylim(-15, 15)
    ax.set_title(title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("body displacement x1 (cm)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


#: Ratio of a log axis's ends below which its minor ticks are labelled too.
MINOR_LABEL_SPAN = 20.0
#: Room above and below the compensated run's range in Fig. 10 (fraction of the range).
CLIP_MARGIN = 0.15


def clipped_range(kept: np.ndarray, other: np.ndarray, time: np.ndarray,
                  margin: float = CLIP_MARGIN) -> tuple[tuple[float, float], float | None]:
    """The y range of ``kept`` (its finite values, padded by ``margin`` of their span), and
    the first time at which ``other`` leaves it (None if it never does)."""
    finite = kept[np.isfinite(kept)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (-1.0, 1.0)
    pad = margin * max(hi - lo, 1e-12)
    lo, hi = lo - pad, hi + pad
    outside = ~np.isfinite(other) | (other < lo) | (other > hi)
    return (lo, hi), (float(time[np.argmax(outside)]) if outside.any() else None)


def compensation(outcomes: dict, road: str, label: str, path: Path) -> Path:
    """Fig. 10: displacement and control force with and without compensation. Both axes
    are scaled to the compensated run (``ft``): the uncompensated one diverges, and on
    its scale the compensated force would be a flat line; where it leaves the axes a note
    says when, and how far it goes."""
    plt = _plt()
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 5.6))
    ft, nocomp = outcomes[run_key(road, "ft")], outcomes[run_key(road, "nocomp")]
    for ax, signal, scale in ((a, "body_displacement", 100.0), (b, "actuator_force", 1e-3)):
        for c, o in (("ft", ft), ("nocomp", nocomp)):
            ax.plot(o.time, o.signals[signal] * scale, **STYLE[c])
        (lo, hi), leaves = clipped_range(ft.signals[signal] * scale,
                                         nocomp.signals[signal] * scale, nocomp.time)
        ax.set_ylim(lo, hi)
        if leaves is not None:
            unit = "cm" if signal == "body_displacement" else "kN"
            peak = np.nanmax(np.abs(nocomp.signals[signal][np.isfinite(
                nocomp.signals[signal])] * scale), initial=0.0)
            ended = (f"; diverged at t = {nocomp.metrics['diverged_time']:.3g} s"
                     if nocomp.metrics.get("diverged") else "")
            ax.text(0.01, 0.04, f"axis clipped to the compensated run: no compensation "
                    f"leaves it at t = {leaves:.3g} s (|peak| {peak:.3g} {unit}{ended})",
                    transform=ax.transAxes, fontsize=7, color=STYLE["nocomp"]["color"],
                    bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    a.set_ylabel("body displacement x1 (cm)")
    b.set_ylabel("control force U (kN)")
    a.set_title(f"With and without delay compensation, τ = 40 ms, {label}")
    return _finish_time_axes(fig, (a, b), path)


def robustness(table: dict[str, list[tuple[float, float, float, bool]]],
               limits: dict[str, float], rate_limit: float, path: Path) -> Path:
    """Delay robustness: x1 RMS and the growth rate of the stroke's oscillation against tau,
    per controller; unstable runs marked, the largest stable delay dotted."""
    plt = _plt()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.4), sharex=True)
    for c, rows in table.items():
        rows = sorted(rows)
        tau = np.array([r[0] for r in rows]) * 1e3
        rms = np.array([r[1] for r in rows]) * 100
        rate = np.array([r[2] for r in rows])
        bad = np.array([r[3] for r in rows])
        style = STYLE[c]
        for ax, y, log in ((top, rms, True), (bottom, np.clip(rate, -2.0, 2.0), False)):
            plot = ax.semilogy if log else ax.plot
            plot(tau[~bad], y[~bad], "o-", color=style["color"], ms=3, lw=1,
                 label=style["label"] if ax is top else None)
            if bad.any():
                plot(tau[bad], y[bad], "x", color=style["color"], ms=8)
            if np.isfinite(limits.get(c, np.nan)):
                ax.axvline(limits[c] * 1e3, color=style["color"], ls=":", lw=1)
    bottom.axhline(rate_limit, color="k", ls="--", lw=0.8, label=f"limit {rate_limit:g} 1/s")
    bottom.set_xlabel("input delay τ (ms)")
    top.set_ylabel("body displacement RMS (cm)")
    bottom.set_ylabel("growth rate of the stroke's\noscillation (1/s), clipped to ±2")
    top.set_title("Delay robustness (x: unstable; dotted: largest stable delay)")
    for ax in (top, bottom):
        ax.grid(alpha=0.3, which="both")
    top.legend(fontsize=7, ncol=2)
    bottom.legend(fontsize=7)
    return _save(fig, path)


def excitation(outcomes: dict, keys: list[tuple[str, str]], path: Path) -> Path:
    """PE monitor: lambda_min(H) over time (Remark 5)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.4))
    for label, key in keys:
        o = outcomes[key]
        lam = o.signals["lambda_min_H"][:-1]
        ax.plot(o.time[:-1], lam, lw=1.0, label=label)
    ax.set_yscale("symlog", linthresh=1e-12)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("λ_min(H) (s)")
    ax.set_title("Persistent-excitation monitor (Remark 5): λ_min(H) > 0 means PE")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def comfort_pareto(cells, z_max: float, path: Path) -> Path:
    """Comfort against road holding and stroke: the mean a_w of every controller in every
    condition of the comfort study (:mod:`cosim.study.comfort`) against its mean tire-load
    ratio peak and stroke peak, one row per road class; colour and marker the controller
    (:mod:`cosim.study.palette`), size the speed; the limits PR2 (ratio = 1) and PR3
    (stroke = z_max) dashed and labelled."""
    plt = _plt()
    classes = list(dict.fromkeys(c.road_class for c in cells))
    fig, axes = plt.subplots(len(classes), 2, figsize=(11, 0.6 + 3.2 * len(classes)),
                             squeeze=False, sharex="col")
    speeds = sorted({c.speed for c in cells})
    sizes = {v: 25 + 45 * i for i, v in enumerate(speeds)}
    panels = (("tire_load_ratio_peak", 1.0, "tire-load ratio peak, eq. (5) (–)",
               "PR2: tire-load ratio = 1"),
              ("suspension_stroke_peak", z_max, "suspension stroke peak (m)",
               f"PR3: z_max = {z_max:g} m"))
    for row, road_class in zip(axes, classes):
        for ax, (metric, limit, _label, limit_label) in zip(row, panels):
            for c in (c for c in cells if c.road_class == road_class):
                style = marker_style(c.controller)
                style.pop("label")
                ax.scatter(c.mean(metric), c.mean("body_acceleration_wk_rms"),
                           s=sizes[c.speed], alpha=0.85, edgecolors="k", linewidths=0.3,
                           **style)
            ax.axvline(limit, color="k", ls="--", lw=0.9)
            ax.annotate(limit_label, (limit, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(-3, -3), textcoords="offset points", rotation=90,
                        ha="right", va="top", fontsize=7)
            ax.set_xlim(0.0, max(limit, _finite_max(cells, metric)) * 1.12)
            ax.set_yscale("log")
            plain_ticks(ax.yaxis)
            ax.grid(alpha=0.3, which="both")
            ax.set_title(f"ISO 8608 class {road_class}", fontsize=9)
        row[0].set_ylabel("ISO 2631 a_w (m/s²)")
    for ax, (_, _, label, _) in zip(axes[-1], panels):
        ax.set_xlabel(label)
    names = list(dict.fromkeys(c.controller for c in cells))
    handles = [plt.Line2D([], [], ls="", markeredgecolor="k", markeredgewidth=0.3,
                          **_legend_marker(n)) for n in names]
    handles += [plt.Line2D([], [], color="0.5", marker="o", ls="", ms=(sizes[v] ** 0.5),
                           label=f"{v:g} m/s") for v in speeds]
    axes[0][1].legend(handles=handles, fontsize=7, loc="upper left",
                      bbox_to_anchor=(1.02, 1.0))
    fig.suptitle("Comfort against road holding and stroke, from rest (means over the seeds)")
    return _save(fig, path)


#: The panels of :func:`vehicle_comfort`: (metric, what it is) of the vehicle study's cells.
VEHICLE_PANELS = (("heave_acceleration_wk_rms", "heave a_w,z (W_k)"),
                  ("vibration_total_value", "vibration total value a_v"),
                  ("pitch_acceleration_we_rms", "pitch a_w,ry (W_e)"),
                  ("roll_acceleration_we_rms", "roll a_w,rx (W_e)"))

#: The layout of :func:`vehicle_comfort` (fixed: no second drawing by ``tight_layout``).
VEHICLE_MARGINS = {"left": 0.07, "right": 0.84, "bottom": 0.17, "top": 0.91, "hspace": 0.2,
                   "wspace": 0.2}


def vehicle_comfort(cells, path: Path) -> Path:
    """The full vehicle's comfort against passive (:mod:`cosim.study.vehicle_comfort`):
    for each road and speed of the study (the ISO conditions, then the events), each
    controller's mean a_w,z, a_v, pitch a_w,ry and roll a_w,rx over passive's mean in the
    same condition, one panel each, on a log axis with passive's 1 dashed. A controller
    with a diverged or failed run in a condition has no mean there: it is drawn open at
    the top of the panel."""
    plt = _plt()
    conditions = list(dict.fromkeys((c.road_class, c.speed) for c in cells))
    names = [n for n in dict.fromkeys(c.controller for c in cells) if n != "passive"]
    by = {(c.controller, c.road_class, c.speed): c for c in cells}
    x = np.arange(len(conditions))
    offsets = 0.6 * (np.arange(len(names)) - (len(names) - 1) / 2) / max(len(names), 1)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True, squeeze=False)
    for ax, (metric, label) in zip(axes.flat, VEHICLE_PANELS):
        for name, dx in zip(names, offsets):
            style = marker_style(name)
            style.pop("label")
            mine = np.array([by[(name, *k)].mean(metric) for k in conditions])
            with np.errstate(divide="ignore", invalid="ignore"):
                ratios = mine / np.array([by[("passive", *k)].mean(metric) for k in conditions])
            failed = np.array([by[(name, *k)].usable < by[(name, *k)].runs
                               for k in conditions])
            ok = np.isfinite(ratios)
            ax.scatter(x[ok] + dx, ratios[ok], s=40, edgecolors="k", linewidths=0.3,
                       **style)
            gone = failed & ~ok
            if gone.any():
                ax.scatter(x[gone] + dx, np.full(gone.sum(), 0.97), s=40, clip_on=False,
                           transform=ax.get_xaxis_transform(), marker=style["marker"],
                           facecolors="none", edgecolors=style.get("color", "k"))
        ax.axhline(1.0, color="k", ls="--", lw=0.9)
        ax.set_yscale("log")
        plain_ticks(ax.yaxis)
        ax.grid(alpha=0.3, which="both")
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("controller / passive (–)")
    for ax in axes[-1]:
        ax.set_xticks(x, [f"{road}, {speed:g} m/s" for road, speed in conditions],
                      rotation=35, ha="right", fontsize=8)
    handles = [plt.Line2D([], [], ls="", markeredgecolor="k", markeredgewidth=0.3,
                          **_legend_marker(n)) for n in names]
    handles.append(plt.Line2D([], [], ls="", marker="o", markerfacecolor="none",
                              markeredgecolor="0.3",
                              label="diverged or failed\n(open, at the top)"))
    axes[0][1].legend(handles=handles, fontsize=7, loc="upper left",
                      bbox_to_anchor=(1.02, 1.0))
    fig.suptitle("The full vehicle's comfort against passive, from rest (means over the seeds)")
    return _save(fig, path, VEHICLE_MARGINS)


def plain_ticks(axis) -> None:
    """Tick labels of a log axis as plain numbers ("0.6", not "6 x 10^-1"); the minor ticks
    labelled only while the axis spans less than :data:`MINOR_LABEL_SPAN` (else they
    collide)."""
    from matplotlib.ticker import FuncFormatter

    def minor(value, _):
        lo, hi = sorted(axis.get_view_interval())
        return f"{value:g}" if lo > 0 and hi / lo < MINOR_LABEL_SPAN else ""

    axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    axis.set_minor_formatter(FuncFormatter(minor))


def _legend_marker(name: str) -> dict:
    style = marker_style(name)
    return {"marker": style["marker"], "color": style.get("color"), "label": style["label"]}


def _finite_max(cells, metric: str) -> float:
    finite = [c.mean(metric) for c in cells if np.isfinite(c.mean(metric))]
    return max(finite, default=0.0)
