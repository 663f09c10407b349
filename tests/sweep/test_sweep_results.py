"""The tables and the plot of a sweep, from synthetic results (no FMU runs): runs.csv,
summary.csv over replicates, the kinds of plot, and what the plot says."""

from __future__ import annotations

import csv

import pytest

from cosim.sweep.execute import SweepResult
from cosim.sweep.spec import expand, spec_from_dict

# -- tables and plots, from a synthetic result --------------------------------------------

def _record(value, diverged=False, error=""):
    metrics = {} if error and value is None else {
        "body_acceleration_wk_rms": value, "diverged": diverged, "success": not error}
    return {"metrics": metrics, "error": error, "elapsed_s": 0.1, "worker": "tcp://w:1"}


def _synthetic(spec_data, values):
    spec = spec_from_dict(spec_data)
    runs = expand(spec)
    records = [_record(*v) if isinstance(v, tuple) else _record(v) for v in values]
    assert len(records) == len(runs)
    return SweepResult(spec, runs, records, elapsed_s=1.0, run_s=0.5, n_workers=2)


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_runs_table_has_one_row_per_run_with_error_column(tmp_path):
    from cosim.sweep.checks import metric_names
    from cosim.sweep.table import write_runs

    result = _synthetic({"run": {"Gamma": 80.0}, "grid": {"delay": [0.0, 0.04],
                                                          "controller": ["ft", "nocomp"]}},
                        [1.0, 1.1, (2.0, True), (None, False, "FMU failed: bad Gamma")])
    path = write_runs(result, tmp_path / "runs.csv")
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    assert header[:4] == ["run", "delay", "controller", "road"]
    assert header[-3:] == ["error", "elapsed_s", "worker"]
    assert set(metric_names()) <= set(header)
    rows = _read_csv(path)
    assert [r["run"] for r in rows] == ["0", "1", "2", "3"]
    assert [(r["delay"], r["controller"]) for r in rows] == [
        ("0.0", "ft"), ("0.0", "nocomp"), ("0.04", "ft"), ("0.04", "nocomp")]
    assert rows[0]["body_acceleration_wk_rms"] == "1.0" and rows[0]["error"] == ""
    assert rows[2]["diverged"] == "true"
    assert rows[3]["error"] == "FMU failed: bad Gamma"
    assert rows[3]["body_acceleration_wk_rms"] == ""
    assert all(r["Gamma"] == "80.0" and r["seed"] == "" for r in rows)


def test_summary_over_seeds_excludes_diverged_and_failed_runs(tmp_path):
    from cosim.sweep.table import summary_rows, write_summary

    values = [1.0, 2.0, 3.0, (9.0, True), 10.0, 20.0, (None, False, "boom"), 30.0]
    result = _synthetic({"grid": {"controller": ["ft", "nocomp"], "seed": [0, 1, 2, 3]},
                         "summary": {"over": ["seed"]}}, values)
    columns, rows = summary_rows(result)
    assert columns[:5] == ["controller", "n_runs", "n_used", "n_diverged", "n_errors"]
    ft, nocomp = rows
    assert (ft["controller"], ft["n_runs"], ft["n_used"], ft["n_diverged"]) == ("ft", 4, 3, 1)
    assert ft["body_acceleration_wk_rms_mean"] == pytest.approx(2.0)
    assert ft["body_acceleration_wk_rms_std"] == pytest.approx(1.0)
    assert (ft["body_acceleration_wk_rms_min"], ft["body_acceleration_wk_rms_max"]) == (1.0, 3.0)
    assert (nocomp["n_used"], nocomp["n_errors"]) == (3, 1)
    assert nocomp["body_acceleration_wk_rms_mean"] == pytest.approx(20.0)
    written = _read_csv(write_summary(result, tmp_path / "summary.csv"))
    assert float(written[1]["body_acceleration_wk_rms_std"]) == pytest.approx(10.0)


@pytest.mark.parametrize("spec_data,n,axes", [
    ({"grid": {"delay": [0.0, 0.02, 0.04], "speed": [10.0, 20.0],
               "controller": ["ft", "nocomp"]}}, 12, ("delay", "speed", ["controller"])),
    ({"grid": {"delay": [0.0, 0.02, 0.04], "controller": ["ft", "nocomp"]}}, 6,
     ("delay", None, ["controller"])),
    ({"grid": {"seed": [0, 1, 2, 3, 4, 5]}, "summary": {"over": ["seed"]}}, 6,
     (None, None, [])),
    ({"grid": {"controller": ["ft", "nocomp"], "seed": [0, 1, 2]},
      "summary": {"over": ["seed"]}}, 6, ("controller", None, [])),
])
def test_plot_kinds(tmp_path, spec_data, n, axes):
    from cosim.sweep.plot import choose_axes, plot_sweep

    values = [1.0 + 0.1 * i for i in range(n)]
    values[1] = (5.0, True)  # a diverged run is marked, not coloured
    result = _synthetic(spec_data, values)
    assert choose_axes(result) == axes
    path = plot_sweep(result, tmp_path / "sweep.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000


def test_the_plot_title_says_what_ran_and_the_axes_have_units(tmp_path):
    """The title comes from the runs, not from the specification's title (which a --grid
    on the command line could have made wrong); the spec's title goes to the metadata."""
    from PIL import Image

    from cosim.sweep.plot import plot_sweep, what_ran

    result = _synthetic({"title": "30 ISO 8608 roads", "run": {"road": "iso8608-C"},
                         "grid": {"delay": [0.0, 0.01, 0.02, 0.03, 0.04, 0.05],
                                  "controller": ["ft", "nocomp"]}},
                        [1.0 + 0.1 * i for i in range(12)])
    assert what_ran(result) == ("body_acceleration_wk_rms [m/s2], 12 runs: delay 6 values "
                                "0 ... 0.05; controller ft, nocomp; road iso8608-C")
    path = plot_sweep(result, tmp_path / "sweep.png")
    assert Image.open(path).info["Title"] == "30 ISO 8608 roads"
