"""``cosim comfort --vehicle full``: its runs, its ranking rule on synthetic cells, a short
study through the native FMUs whose verdicts are recomputed here from its summary.csv, the
refusal of bad settings, and Ctrl-C keeping the runs done."""

from __future__ import annotations

import csv
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.cli.main import main
from cosim.engine.point import RunPoint
from cosim.engine.vehicle_point import VehiclePoint
from cosim.study.comfort import Cell
from cosim.study.vehicle_comfort import VehicleComfortSettings, vehicle_comfort_runs
from cosim.study.vehicle_verdicts import condition_ranks, overall_ranks


def test_the_runs_pair_the_vehicle_with_the_quarter_car_on_every_road():
    settings = VehicleComfortSettings(tuned=(("Gamma", 10.0),))
    runs = vehicle_comfort_runs(settings)
    # 9 ISO conditions x 3 seeds + 2 events, 5 controllers, 2 models.
    assert len(runs) == (9 * 3 + 2) * 5 * 2
    assert len({r.key for r in runs}) == len(runs)
    vehicle = [r.point for r in runs if r.key.startswith("vehicle/")]
    quarter = [r.point for r in runs if r.key.startswith("quarter/")]
    assert all(isinstance(p, VehiclePoint) for p in vehicle)
    assert all(isinstance(p, RunPoint) for p in quarter)
    assert all(p.plant_parameters == (("heave_0", 0.0),) for p in vehicle)
    assert all(p.plant_parameters == (("x1_0", 0.0),) for p in quarter)
    assert all(p.delay == 0.04 for p in vehicle + quarter)
    bumps = [p for p in vehicle if p.road == "bump"]
    assert len(bumps) == 5 and all(p.bump_side == "left" and p.stop_time == 5.0 for p in bumps)
    assert all(p.past_end == "hold" for p in vehicle + quarter if p.road == "belgian-block")
    assert {p.controller for p in vehicle} == {"passive", "skyhook", "lqr", "ft"}
    tuned = [r.point for r in runs if "/ft-tuned/" in r.key]
    assert len(tuned) == 58 and all(p.parameters == (("Gamma", 10.0),) for p in tuned)


def _cell(name, road, aw, usable=2):
    stats = {"m": dict(mean=aw, std=0.0, min=aw, max=aw)}
    return Cell(name, road, 20.0, 2, usable, stats, {"m": {0: aw, 1: aw}})


def test_a_controller_that_diverged_is_not_ranked_there_and_comes_last_overall():
    cells = [_cell("passive", "B", 1.0), _cell("lqr", "B", 0.9), _cell("ft", "B", 0.5),
             _cell("passive", "C", 2.0), _cell("lqr", "C", 1.9), _cell("ft", "C", 0.2, 1)]
    assert condition_ranks(cells, "B", 20.0, "m") == {"passive": 3, "lqr": 2, "ft": 1}
    assert condition_ranks(cells, "C", 20.0, "m") == {"passive": 2, "lqr": 1, "ft": None}
    ranks, ratio, failed = overall_ranks(cells, [("B", 20.0), ("C", 20.0)], "m")
    assert failed == {"ft"}
    assert ranks == {"lqr": 1, "passive": 2, "ft": 3}  # ft's ratio is the lowest, but it failed
    assert ratio["lqr"] == pytest.approx((0.9 + 0.95) / 2)


@pytest.fixture(scope="module")
def vehicle_fmu_dir(native_fmus, native_vehicle_fmu, tmp_path_factory):
    """A ``--fmu-dir`` whose ``native/`` holds the native FMUs and the native vehicle."""
    root = tmp_path_factory.mktemp("vehicle_comfort_fmus")
    (root / "native").mkdir()
    for name, path in {**native_fmus, "VehicleRidePlant": native_vehicle_fmu}.items():
        (root / "native" / f"{name}.fmu").symlink_to(path)
    return root


def _summary(path: Path) -> dict:
    with path.open(newline="") as fh:
        return {(r["model"], r["controller"], r["road"], float(r["speed"])): r
                for r in csv.DictReader(fh)}


def _ranks(rows, model, metric, roads, speed_of):
    """Per condition, the ranks of the usable controllers by their mean, computed here."""
    out = {}
    for road in roads:
        here = {k[1]: r for k, r in rows.items() if k[0] == model and k[2] == road}
        ok = sorted((c for c, r in here.items() if r["usable"] == r["runs"]),
                    key=lambda c: float(here[c][f"{metric}_mean"]))
        out[road] = {c: (ok.index(c) + 1 if c in ok else None) for c in here}
    return out


@pytest.mark.integration
def test_a_short_vehicle_study_writes_verdicts_that_follow_from_its_summary(
        tmp_path, vehicle_fmu_dir, capsys):
    out = tmp_path / "vc"
    code = main(["comfort", "--vehicle", "full", "--classes", "C", "--speeds", "20",
                 "--seeds", "0,1", "--stop-time", "1.5", "--event-stop-time", "1",
                 "--workers", "2", "--out", str(out), "--fmu-dir", str(vehicle_fmu_dir)])
    assert code == 0
    for name in ("report.md", "summary.csv", "runs.csv", "comfort.json"):
        assert (out / name).stat().st_size > 500
    with (out / "runs.csv").open(newline="") as fh:
        runs = list(csv.DictReader(fh))
    assert len(runs) == (2 + 2) * 4 * 2
    rows = _summary(out / "summary.csv")
    lqr = [float(r["heave_acceleration_wk_rms"]) for r in runs
           if r["model"] == "vehicle" and r["controller"] == "lqr" and r["road"] == "iso8608-C"]
    assert float(rows[("vehicle", "lqr", "C", 20.0)]["heave_acceleration_wk_rms_mean"]) == \
        pytest.approx(np.mean(lqr), rel=1e-12)
    report = (out / "report.md").read_text()
    statements = {m.group(1): m.group(0) for m in re.finditer(r"^- (\w[\w-]*): overall.*$",
                                                             report, re.M)}
    roads = ("C", "belgian-block", "bump-left")
    quarter = _ranks(rows, "quarter", "body_acceleration_wk_rms", roads, 20.0)
    vehicle = _ranks(rows, "vehicle", "heave_acceleration_wk_rms", roads, 20.0)
    controllers = ("passive", "skyhook", "lqr", "ft")
    for name in controllers:
        same = sum(quarter[r][name] == vehicle[r][name] for r in roads)
        assert f"the same rank in {same} of 3 conditions" in statements[name]
        roll = float(rows[("vehicle", name, "bump-left", 12.5)]["roll_peak_mean"])
        assert f"roll peak {1e3 * roll:.3g} mrad" in statements[name]
    # One ISO condition: the overall order is that condition's, a failed controller last.
    line = re.search(r"^- Overall order[^:]*: quarter car (.*)$", report, re.M).group(1)
    printed = dict(zip(("quarter", "vehicle"), line.split("; vehicle (a_w,z) ")))
    order = {}
    for model, metric in (("quarter", "body_acceleration_wk_rms"),
                          ("vehicle", "heave_acceleration_wk_rms")):
        cell = {c: rows[(model, c, "C", 20.0)] for c in controllers}
        order[model] = sorted(controllers, key=lambda c: (
            cell[c]["usable"] != cell[c]["runs"], float(cell[c][f"{metric}_mean"])))
        assert re.findall(r"([\w-]+) \(", printed[model]) == order[model]
    for name in controllers:
        keeps = order["quarter"].index(name) == order["vehicle"].index(name)
        assert ("(keeps its" if keeps else "(does not keep its") in statements[name]
    assert math.isfinite(float(rows[("vehicle", "ft", "bump-left", 12.5)]["roll_peak_mean"]))
    stdout = capsys.readouterr().out
    assert "lqr: overall rank" in stdout
    # The figure of the verdicts: written, named by the report and by the command's last line.
    assert (out / "figures" / "vehicle_comfort.png").stat().st_size > 20_000
    assert "](figures/vehicle_comfort.png)" in report
    assert stdout.rstrip().endswith("comfort.json, figures/vehicle_comfort.png")


def test_bad_vehicle_study_settings_are_refused_naming_each(tmp_path, capsys):
    out = tmp_path / "vc"
    code = main(["comfort", "--vehicle", "full", "--speeds", "20,x", "--fmi", "3",
                 "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert "--speeds: '20,x'" in err and "--fmi 3" in err and "Traceback" not in err
    code = main(["comfort", "--vehicle", "full", "--classes", "C,Q", "--stop-time", "2",
                 "--out", str(out)])
    assert code == 2 and "iso8608-Q" in capsys.readouterr().err
    code = main(["comfort", "--event-speed", "10", "--out", str(out)])
    assert code == 2 and "--event-speed applies to --vehicle full only" in \
        capsys.readouterr().err
    with pytest.raises(SystemExit) as stopped:  # argparse's own refusal
        main(["comfort", "--vehicle", "full", "--event-speed", "0", "--out", str(out)])
    assert stopped.value.code == 2 and "--event-speed" in capsys.readouterr().err
    assert not out.exists()


@pytest.fixture(scope="module")
def python_fmu_dir(fmus, vehicle_fmu, tmp_path_factory):
    """A ``--fmu-dir`` of the Python FMUs and the Python vehicle (slow runs: Ctrl-C finds
    them going)."""
    root = tmp_path_factory.mktemp("vehicle_comfort_python")
    for name, path in {**fmus, "VehicleRidePlant": vehicle_fmu}.items():
        (root / f"{name}.fmu").symlink_to(path)
    return str(root)


@pytest.mark.integration
def test_an_interrupted_vehicle_study_keeps_its_runs(tmp_path, python_fmu_dir):
    from cli.test_interrupts import Command, _check_stopped, _has_workers

    cmd = Command(["comfort", "--vehicle", "full", "--classes", "C", "--speeds", "20",
                   "--seeds", "0,1", "--stop-time", "20", "--workers", "2", "--out", "c",
                   "--fmu-dir", python_fmu_dir], tmp_path)
    cmd.wait_for(_has_workers(cmd, 2), "worker processes")
    time.sleep(3.0)
    took, _, err, pids = cmd.interrupt()
    _check_stopped(cmd, took, err, pids)
    assert "cosim comfort: interrupted after" in err and "of 32 runs" in err
    rows = (tmp_path / "c" / "runs.csv").read_text().splitlines()
    assert rows[0].startswith("run,model,controller") and len(rows) - 1 < 32
    assert not (tmp_path / "c" / "report.md").exists()
