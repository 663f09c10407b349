"""The picture of one run, or of several overlaid (``cosim run`` writes ``OUT/run.png``;
``cosim plot DIR ...`` overlays runs): road, body displacement, body acceleration and its
ISO 2631-1 W_k-weighted value, suspension stroke against z_max, tire-load ratio against 1,
the force command U and what the plant received, U(t - tau), with units.

Each signal is drawn from an :class:`~cosim.engine.envelope.Envelope`: a line where a
bucket holds one row, the band between minimum and maximum where it holds several.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.defaults import Z_MAX
from cosim.engine.envelope import WEIGHTED, Envelope, stride_for
from cosim.engine.results import result_blocks
from cosim.study.palette import look

#: The panels: (title, [(signal, label)], limits drawn as dashed lines).
PANELS = (
    ("road height", [("road_height", "z_r")], ()),
    ("body displacement", [("body_displacement", "x1")], ()),
    ("body acceleration", [("body_acceleration", "dx2/dt"), (WEIGHTED, "W_k-weighted")], ()),
    ("suspension stroke", [("suspension_stroke", "x1 - x3")], (Z_MAX, -Z_MAX)),
    ("tire-load ratio, eq. (5)", [("tire_load_ratio", "|F_t + F_b| / ((m_s + m_u) g)")],
     (1.0,)),
    ("actuator force", [("actuator_force", "U(t)"), ("actuator_force_delayed", "U(t - tau)")],
     ()),
)
#: Units of the signals the result files do not describe.
EXTRA_UNITS = {WEIGHTED: "m/s2"}


@dataclass
class RunView:
    """What the figure draws of one run."""

    label: str
    time: np.ndarray
    bands: dict[str, tuple[np.ndarray, np.ndarray]]
    units: dict[str, str]
    stride: int = 1
    controller: str | None = None
    """The run's controller (its colour in the project's palette when runs are overlaid)."""


def view(label: str, envelope: Envelope, units: dict[str, str],
         controller: str | None = None) -> RunView:
    time, bands = envelope.arrays()
    return RunView(label, time, bands, {**EXTRA_UNITS, **units}, envelope.stride, controller)


def view_of_file(label: str, path: str | Path, units: dict[str, str], rows: int,
                 step: float, controller: str | None = None) -> RunView:
    """The view of a result file (read in blocks, bounded memory); ``rows`` is about how
    many rows it holds (for the bucket size)."""
    columns, blocks = result_blocks(path)
    envelope = Envelope(columns, stride_for(rows), step)
    for block in blocks:
        envelope.update(block[:, 0], block[:, 1:])
    return view(label, envelope, units, controller)


#: Named roads driven at a speed (their folders' metrics.json may predate the road's label).
_DRIVEN_ROADS = ("iso8608-", "bumpy-random", "rough-lane", "belgian-block")


def describe_run(metrics: dict) -> str:
    """What ran, from a ``cosim run`` folder's ``metrics.json`` (its settings and its road's
    provenance): ``"ft on ISO 8608 class C (seed 3) at 20 m/s, tau = 40 ms, h = 0.001 s"``."""
    settings = {k: v.get("value") for k, v in metrics.get("settings", {}).items()
                if isinstance(v, dict)}
    road = metrics.get("provenance", {}).get("road", {})
    label = road.get("label")
    if label is None:  # written before the label was recorded
        spec = str(road.get("spec", settings.get("road", "?")))
        label = road.get("name", spec)
        speed = road.get("speed", settings.get("speed"))
        if speed is not None and (spec.startswith(_DRIVEN_ROADS) or spec.endswith(".crg")):
            label = f"{label} at {speed:g} m/s"
    parts = [f"{settings.get('controller', '?')} on {label}"]
    if settings.get("delay") is not None:
        parts.append(f"tau = {settings['delay'] * 1e3:g} ms")
    if settings.get("step") is not None:
        parts.append(f"h = {settings['step']:g} s")
    return ", ".join(parts)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def run_colours(views: list[RunView], cycle: list[str]) -> list[str]:
    """A colour per overlaid run: its controller's in the project's palette when every run
    has a different controller the palette knows, else the colour cycle's."""
    controllers = [v.controller for v in views]
    if len(set(controllers)) == len(views) and all(look(c) for c in controllers):
        return [look(c).colour for c in controllers]
    return list(cycle)


def plot_runs(views: list[RunView], path: str | Path, title: str = "", note: str = "") -> Path:
    """Write the figure of the runs ``views`` to ``path``: for one run a colour per signal,
    for several a colour per run (the second signal of a panel dashed). ``note``, in red
    above the title, says what a partial run holds ("INTERRUPTED at t = 2.31 s of 5 s")."""
    plt = _plt()
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(9, 2.0 * len(PANELS)), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    if len(views) > 1:
        colours = run_colours(views, colours)
    for ax, (panel, signals, limits) in zip(axes, PANELS):
        unit = ""
        for r, run in enumerate(views):
            for s, (name, label) in enumerate(signals):
                if name not in run.bands:
                    continue
                low, high = run.bands[name]
                unit = unit or run.units.get(name, "")
                # One run: a colour per signal; several: a colour per run, its second
                # signal in a panel dashed.
                colour = colours[(r if len(views) > 1 else s) % len(colours)]
                style = "--" if len(views) > 1 and s else "-"
                text = f"{run.label}: {label}" if len(views) > 1 else label
                if np.array_equal(low, high, equal_nan=True):
                    ax.plot(run.time, low, color=colour, ls=style, lw=0.8, label=text)
                else:
                    ax.fill_between(run.time, low, high, color=colour, alpha=0.35, lw=0,
                                    label=f"{text} (min-max over {run.stride} steps)")
                    ax.plot(run.time, low, run.time, high, color=colour, lw=0.4)
        for i, limit in enumerate(limits):
            ax.axhline(limit, color="k", ls=":", lw=0.8, label=None if i else "limit")
        ax.set_ylabel(f"{panel}\n[{unit}]" if unit else panel, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    if note:
        title = f"{note}\n{title}" if title else note
    if title:
        fig.suptitle(title, fontsize=9, color="tab:red" if note else "black",
                     fontweight="bold" if note else "normal")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
