"""One palette for the project's controllers: every controller has its own colour and its
own marker, the same in every figure."""

from __future__ import annotations

from cosim.engine.controllers import CONTROLLER_PRESETS
from cosim.study import figures
from cosim.study.comfort import TUNED
from cosim.study.palette import LOOKS, line_style, marker_style


def test_every_controller_has_its_own_colour_and_marker():
    names = [*CONTROLLER_PRESETS, TUNED]
    assert set(names) <= set(LOOKS)
    colours = [LOOKS[n].colour.lower() for n in names]
    markers = [LOOKS[n].marker for n in names]
    assert len(set(colours)) == len(names), colours
    assert len(set(markers)) == len(names), markers
    # passive and "LQR without predictor" were both grey in the comfort figure
    assert LOOKS["passive"].colour != LOOKS["lqr-nopredict"].colour
    assert len({LOOKS[n].label for n in names}) == len(names)


def test_the_figures_draw_with_the_palette():
    for name in LOOKS:
        assert figures.STYLE[name]["color"] == LOOKS[name].colour == marker_style(name)["color"]
        assert line_style(name)["ls"] == LOOKS[name].line
    assert line_style("unknown") == {"lw": 1.0, "label": "unknown"}
