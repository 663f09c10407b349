"""The picture of a run and of several overlaid: what its title says (the speed on a road
driven at a speed, each run's controller, road and delay), and the palette's colours."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.cli import plot as plot_command
from cosim.cli import run as run_command
from cosim.cli.main import main
from cosim.study.palette import LOOKS
from cosim.study.run_figure import RunView, describe_run, run_colours


def _metrics(road_record: dict, **settings) -> dict:
    return {"settings": {k: {"value": v, "source": "option"} for k, v in settings.items()},
            "provenance": {"road": road_record}}


def test_a_run_is_described_by_its_controller_road_speed_and_delay():
    metrics = _metrics({"spec": "iso8608-C", "name": "ISO 8608 class C (seed 3)",
                        "label": "ISO 8608 class C (seed 3) at 20 m/s", "speed": 20.0},
                       controller="ft", road="iso8608-C", delay=0.04, step=0.001)
    assert describe_run(metrics) == ("ft on ISO 8608 class C (seed 3) at 20 m/s, tau = 40 ms, "
                                     "h = 0.001 s")


def test_a_folder_written_before_the_road_label_still_gets_the_speed():
    old = _metrics({"spec": "iso8608-D", "name": "ISO 8608 class D (seed 0)", "speed": 30.0},
                   controller="lqr", delay=0.02)
    assert describe_run(old) == "lqr on ISO 8608 class D (seed 0) at 30 m/s, tau = 20 ms"
    csv = _metrics({"spec": "my.csv", "name": "my.csv", "speed": 30.0}, controller="passive")
    assert describe_run(csv) == "passive on my.csv"  # in time or in distance: unknown
    assert describe_run({}) == "? on ?"


def _view(controller):
    return RunView(controller or "x", np.zeros(2), {}, {}, controller=controller)


def test_overlaid_runs_take_their_controllers_colours_when_they_differ():
    cycle = ["c0", "c1", "c2"]
    views = [_view("passive"), _view("lqr-nopredict"), _view("ft")]
    assert run_colours(views, cycle) == [LOOKS[c].colour for c in ("passive", "lqr-nopredict",
                                                                   "ft")]
    assert run_colours([_view("ft"), _view("ft")], cycle) == cycle  # same controller twice
    assert run_colours([_view("ft"), _view(None)], cycle) == cycle


@pytest.mark.integration
def test_run_and_plot_titles_name_the_speed_controller_road_and_delay(fmus, tmp_path,
                                                                      monkeypatch, capsys):
    titles = []

    def recording(real):
        def plot_runs(views, path, title="", **options):
            titles.append(title)
            return real(views, path, title=title, **options)
        return plot_runs

    monkeypatch.setattr(run_command, "plot_runs", recording(run_command.plot_runs))
    monkeypatch.setattr(plot_command, "plot_runs", recording(plot_command.plot_runs))
    fmu_dir = str(next(iter(fmus.values())).parent)
    for controller, delay in (("ft", "0.04"), ("passive", "0.02")):
        assert main(["run", "--controller", controller, "--road", "iso8608-C", "--speed", "20",
                     "--delay", delay, "--stop-time", "0.5", "--out",
                     str(tmp_path / controller), "--fmu-dir", fmu_dir]) == 0
    out = capsys.readouterr().out
    assert "ft on ISO 8608 class C (seed 0) at 20 m/s, tau = 40 ms" in out  # the summary
    assert titles[0].startswith("ft on ISO 8608 class C (seed 0) at 20 m/s, tau = 40 ms")
    figure = tmp_path / "both.png"
    assert main(["plot", str(tmp_path / "ft"), str(tmp_path / "passive"), "--out",
                 str(figure)]) == 0
    assert titles[-1].splitlines() == [
        "ft: ft on ISO 8608 class C (seed 0) at 20 m/s, tau = 40 ms, h = 0.001 s",
        ("passive: passive on ISO 8608 class C (seed 0) at 20 m/s, tau = 20 ms, "
         "h = 0.001 s")]
    assert figure.stat().st_size > 30_000
