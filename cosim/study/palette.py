"""One colour, marker and line style per controller of the project, used by every figure
(the reproduction's figures, the comfort study, the Bode figure, ``cosim plot``, the sweep
and the tuning plots), so that a controller looks the same wherever it is drawn.

Black and dark grey are left for the limits and the reference models drawn over the runs.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Look:
    """How one controller is drawn."""

    colour: str
    marker: str
    line: str
    """Matplotlib line style (``"-"``, ``"--"``, ``"-."``, ``":"``)."""
    label: str
    width: float = 1.2


#: Every controller of :data:`cosim.engine.controllers.CONTROLLER_PRESETS`, and the
#: comfort study's ``ft-tuned``.
LOOKS = {
    "passive": Look("#7f7f7f", "o", "-", "passive"),
    "ft": Look("#1f77b4", "s", "-", "finite-time (proposed)"),
    "ft-tuned": Look("#000080", "P", "--", "finite-time, tuned gains"),
    "emod": Look("#ff7f0e", "D", "--", "e-modification"),
    "sigma": Look("#bcbd22", "d", "-", "sigma-modification", 1.0),
    "gradient": Look("#9467bd", "v", "-", "gradient", 1.0),
    "frozen": Look("#7b68ee", "8", ":", "frozen weights", 1.0),
    "nocomp": Look("#d62728", "X", "-", "finite-time, no compensation"),
    "skyhook": Look("#8c564b", "^", "-.", "skyhook", 1.0),
    "groundhook": Look("#b8860b", "<", "-.", "groundhook", 1.0),
    "hybrid": Look("#e377c2", ">", "-.", "hybrid", 1.0),
    "lqr": Look("#2ca02c", "*", "-.", "LQR with predictor"),
    "lqr-nopredict": Look("#17becf", "h", ":", "LQR without predictor", 1.0),
}
#: How a name the palette does not know is drawn (the colour cycle gives it a colour).
UNKNOWN_MARKER = "."


def look(name: str) -> Look | None:
    """The look of controller ``name`` (None when the palette does not know it)."""
    return LOOKS.get(name)


def line_style(name: str) -> dict:
    """Keyword arguments of ``Axes.plot`` for a line of controller ``name``."""
    known = LOOKS.get(name)
    if known is None:
        return {"lw": 1.0, "label": name}
    return {"color": known.colour, "ls": known.line, "lw": known.width, "label": known.label}


def marker_style(name: str) -> dict:
    """Keyword arguments of ``Axes.scatter`` / ``Axes.plot`` for points of ``name``."""
    known = LOOKS.get(name)
    if known is None:
        return {"marker": UNKNOWN_MARKER, "label": name}
    return {"color": known.colour, "marker": known.marker, "label": known.label}
