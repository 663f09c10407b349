"""The reproduction's figures from made-up outcomes: Fig. 10 is scaled to the compensated
run, with a note where the diverging run leaves the axes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cosim.study import figures
from cosim.study.keys import run_key


def test_the_range_is_the_kept_runs_and_the_other_leaves_it_when_it_first_goes_out():
    t = np.linspace(0.0, 1.0, 11)
    kept = np.linspace(-1.0, 1.0, 11)  # span 2: padded by 0.3 each side
    other = np.where(t < 0.55, 0.0, 50.0)
    (lo, hi), leaves = figures.clipped_range(kept, other, t)
    assert (lo, hi) == pytest.approx((-1.3, 1.3))
    assert leaves == pytest.approx(0.6)
    assert figures.clipped_range(kept, np.zeros(11), t)[1] is None
    nan_after = np.where(t < 0.25, 0.0, np.nan)  # a run that stopped counts as gone
    assert figures.clipped_range(kept, nan_after, t)[1] == pytest.approx(0.3)


def _outcome(time, x1, force, diverged_time=None):
    return SimpleNamespace(time=time, signals={"body_displacement": x1, "actuator_force": force},
                           metrics={"diverged": diverged_time is not None,
                                    "diverged_time": diverged_time})


def test_fig10_is_drawn_on_the_compensated_runs_scale(tmp_path, monkeypatch):
    t = np.linspace(0.0, 2.0, 2001)
    ft = _outcome(t, 0.06 * np.exp(-3 * t), 800.0 * np.sin(20 * t))
    blow = np.where(t < 0.5, 1.0, np.nan) * np.exp(12 * t)
    nocomp = _outcome(t, 0.06 * blow, 500.0 * blow * np.sin(30 * t), diverged_time=0.5)
    drawn = []

    def finish(fig, axes, path):
        drawn.append(axes)
        return figures._save(fig, path)

    monkeypatch.setattr(figures, "_finish_time_axes", finish)
    figures.compensation({run_key("b", "ft"): ft, run_key("b", "nocomp"): nocomp}, "b",
                         "road b", tmp_path / "fig10.png")
    displacement, force = drawn[0]
    assert force.get_ylim() == pytest.approx((-0.8 - 0.24, 0.8 + 0.24), rel=1e-3)  # kN
    assert displacement.get_ylim()[1] == pytest.approx(6.0 + 0.9, rel=1e-3)  # cm
    assert (tmp_path / "fig10.png").stat().st_size > 20_000
    notes = [t.get_text() for t in force.texts]
    assert len(notes) == 1 and "diverged at t = 0.5 s" in notes[0]
    assert "no compensation leaves it at t =" in notes[0]


def _vehicle_cell(name, road, value, usable=2):
    """A vehicle study's cell whose four plotted metrics all have the mean ``value``."""
    from cosim.study.comfort import Cell

    stats = {metric: dict(mean=value, std=0.0, min=value, max=value)
             for metric, _ in figures.VEHICLE_PANELS}
    return Cell(name, road, 20.0, 2, usable, stats)


def test_the_vehicle_comfort_figure_draws_each_controller_over_passive(tmp_path, monkeypatch):
    nan = float("nan")
    cells = [_vehicle_cell("passive", "C", 2.0), _vehicle_cell("lqr", "C", 1.8),
             _vehicle_cell("ft", "C", 3.0),
             _vehicle_cell("passive", "bump-left", 0.5), _vehicle_cell("lqr", "bump-left", 0.4),
             _vehicle_cell("ft", "bump-left", nan, usable=1)]
    drawn = []

    def save(fig, path, margins=None):
        drawn.append(fig)
        return original(fig, path, margins)

    original = figures._save
    monkeypatch.setattr(figures, "_save", save)
    path = figures.vehicle_comfort(cells, tmp_path / "figures" / "vehicle_comfort.png")
    assert path.stat().st_size > 20_000
    panels = drawn[0].axes[:4]
    assert [ax.get_title() for ax in panels] == [label for _, label in figures.VEHICLE_PANELS]
    for ax in panels:
        lqr, ft, ft_failed = ax.collections
        # lqr: 1.8 / 2.0 on C, 0.4 / 0.5 on the bump; ft: 3.0 / 2.0 on C, failed on the bump.
        np.testing.assert_allclose(lqr.get_offsets()[:, 1], [0.9, 0.8], rtol=1e-12)
        np.testing.assert_allclose(ft.get_offsets()[:, 1], [1.5], rtol=1e-12)
        assert ft.get_offsets()[0, 0] < 0.5 < ft_failed.get_offsets()[0, 0]  # C, then bump
        assert ft_failed.get_offsets()[0, 1] == pytest.approx(0.97)  # at the panel's top
    labels = [t.get_text() for t in panels[-1].get_xticklabels()]
    assert labels == ["C, 20 m/s", "bump-left, 20 m/s"]
