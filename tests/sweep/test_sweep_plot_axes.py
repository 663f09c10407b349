"""The sweep plot's axes: a seed (and any text key) is a category, drawn as points that are
never joined; a quantity (delay, speed) is a continuous axis with lines."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from cosim.metrics import metric_label
from cosim.study.palette import LOOKS
from cosim.sweep import plot as sweep_plot
from cosim.sweep.execute import SweepResult
from cosim.sweep.spec import expand, spec_from_dict


def _result(spec_data, values):
    spec = spec_from_dict(spec_data)
    runs = expand(spec)
    records = [{"metrics": {"body_acceleration_wk_rms": v, "diverged": False, "success": True},
                "error": "", "elapsed_s": 0.1, "worker": "w"} for v in values]
    return SweepResult(spec, runs, records, elapsed_s=1.0, run_s=0.5, n_workers=1)


@pytest.fixture
def drawn(monkeypatch):
    """The axes of the figure plot_sweep draws (kept open to look at)."""
    figures, close = [], plt.close
    monkeypatch.setattr(plt, "close", figures.append)
    yield lambda: figures[-1].axes[0]
    for fig in figures:
        close(fig)


def test_a_seed_is_a_category_drawn_as_points_not_joined(tmp_path, drawn):
    seeds = [0, 1, 2, 5, 9]
    result = _result({"grid": {"seed": seeds}}, [1.0, 1.3, 0.9, 1.1, 1.2])
    assert sweep_plot.choose_axes(result) == ("seed", None, [])
    sweep_plot.plot_sweep(result, tmp_path / "sweep.png")
    ax = drawn()
    lines = [line for line in ax.get_lines() if len(line.get_xdata())]
    assert lines and all(line.get_linestyle() == "None" for line in lines)
    # evenly spaced categories labelled with the seeds, not a numeric axis 0 ... 9
    assert [t.get_text() for t in ax.get_xticklabels()] == [str(s) for s in seeds]
    np.testing.assert_allclose(lines[0].get_xdata(), range(len(seeds)))
    np.testing.assert_allclose(lines[0].get_ydata(), [1.0, 1.3, 0.9, 1.1, 1.2])


def test_seeds_beside_a_quantity_are_lines_over_the_quantity_one_per_seed(tmp_path, drawn):
    result = _result({"grid": {"delay": [0.0, 0.02, 0.04], "seed": [0, 1]}},
                     [1.0, 1.1, 1.2, 1.3, 1.4, 1.5])
    assert sweep_plot.choose_axes(result) == ("delay", None, ["seed"])
    sweep_plot.plot_sweep(result, tmp_path / "sweep.png")
    lines = drawn().get_lines()
    assert len(lines) == 2 and all(line.get_linestyle() == "-" for line in lines)
    np.testing.assert_allclose(lines[0].get_xdata(), [0.0, 0.02, 0.04])


def test_controllers_as_categories_take_the_palettes_colours(tmp_path, drawn):
    result = _result({"grid": {"controller": ["passive", "lqr-nopredict", "ft"]}},
                     [1.0, 1.2, 3.0])
    sweep_plot.plot_sweep(result, tmp_path / "sweep.png")
    lines = [line for line in drawn().get_lines() if len(line.get_xdata())]
    assert [line.get_color() for line in lines] == [
        LOOKS[c].colour for c in ("passive", "lqr-nopredict", "ft")]
    assert all(line.get_linestyle() == "None" for line in lines)


def test_the_vdv_axis_reads_as_a_power():
    assert metric_label("vdv") == "vdv [m/s^1.75]"
    assert metric_label("body_acceleration_wk_rms") == "body_acceleration_wk_rms [m/s2]"
