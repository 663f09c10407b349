"""``cosim sweep --vehicle full`` (issue 23, item 3): the full vehicle as a run kind of the
sweep (cosim/sweep/kinds.py): its key in the file and on the command line, its plant's
parameters and metrics checked before any run, its runs on Dask and as a pickled task, its
``runs.csv`` columns (the body's comfort, every quarter-car metric per corner) and its plot;
and the quarter car's columns as they were."""

from __future__ import annotations

import argparse
import csv
import json
import math
import pickle

import pytest

from cosim.cli.sweep import add_parser, cmd_sweep
from cosim.engine.vehicle_run import VEHICLE_FMU, run_vehicle
from cosim.errors import ConfigurationError
from cosim.metrics import METRIC_NAMES
from cosim.metrics.vehicle import flat_vehicle_metrics
from cosim.sweep.checks import metric_names, required_fmus, validate
from cosim.sweep.execute import SweepResult, execute_run
from cosim.sweep.kinds import FULL_VEHICLE, QUARTER_CAR
from cosim.sweep.spec import SweepSpecError, expand, load_spec, spec_from_dict
from cosim.sweep.table import run_rows

#: ISO 2631-1:1997, 8.2.2, comfort of a seated person: the factors of the pitch and roll on
#: the seat surface [m/rad], written here apart from the code.
R_PITCH, R_ROLL = 0.40, 0.63
#: The corners, front left to rear right.
CORNERS = ("fl", "fr", "rl", "rr")


def _parse(argv):
    parser = argparse.ArgumentParser(prog="cosim")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    return parser.parse_args(argv)


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# -- the specification, without an FMU ----------------------------------------------------

def test_the_vehicle_key_chooses_the_run_kind_and_its_defaults(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text('vehicle = "full"\n[run]\nstop_time = 1.0\n"plant.heave_0" = 0.02\n'
                    '[grid]\ncontroller = ["passive", "skyhook"]\n')
    spec = load_spec(path)
    validate(spec)
    assert spec.kind is FULL_VEHICLE and spec.metric == "vibration_total_value"
    assert required_fmus(spec) == ("VehicleRidePlant", "BaselineController")
    assert FULL_VEHICLE.plant_fmu == VEHICLE_FMU
    assert all(run.kind is FULL_VEHICLE for run in expand(spec))
    assert spec.to_dict()["vehicle"] == "full"
    # Without the key: the quarter car, as before.
    quarter = spec_from_dict({"grid": {"controller": ["passive", "ft"]}})
    assert quarter.kind is QUARTER_CAR and quarter.metric == "body_acceleration_wk_rms"
    assert required_fmus(quarter) == ("QuarterCarPlant", "SuspensionController")


def test_the_quarter_cars_runs_table_keeps_its_columns():
    """The columns of runs.csv before the vehicle came: the keys, METRIC_NAMES but the
    message (listed here from the metrics module, not from the sweep), the last three."""
    spec = spec_from_dict({"grid": {"delay": [0.0, 0.04]}})
    result = SweepResult(spec, expand(spec), [None, None], 1.0, 0.5, 1)
    columns, _ = run_rows(result)
    assert columns == ["run", "delay", "road", "controller", "speed", "seed", "stop_time",
                       "step", *(n for n in METRIC_NAMES if n != "message"), "error",
                       "elapsed_s", "worker"]


def test_vehicle_problems_are_named_before_any_run():
    """The vehicle's parameters against VehicleRidePlant (not the quarter car's plant), its
    metrics (the quarter car's default is not one of them), a bad vehicle value."""
    with pytest.raises(SweepSpecError, match="vehicle must be one of 'quarter', 'full', "
                                             "got 'half'"):
        spec_from_dict({"vehicle": "half"})
    spec = spec_from_dict({"vehicle": "full", "run": {"plant.x1_0": 0.1, "plant.a": -1.0},
                           "plot": {"metric": "body_acceleration_wk_rms"}})
    with pytest.raises(SweepSpecError) as info:
        validate(spec)
    problems = info.value.problems
    assert len(problems) == 3, problems
    text = " ".join(problems)
    assert "plant.x1_0 is not a parameter of the plant (VehicleRidePlant)" in text
    assert "plant.a" in text and "out of range" in text
    assert "Unknown metric 'body_acceleration_wk_rms' of the full vehicle" in text
    assert "body_acceleration_wk_rms_fl" in text  # the names it has
    # The quarter car refuses the vehicle's parameter, as before.
    with pytest.raises(SweepSpecError, match="plant.heave_0 is not a parameter of the plant "
                                             r"\(QuarterCarPlant\)"):
        validate(spec_from_dict({"run": {"plant.heave_0": 0.02}}))


def test_the_command_line_vehicle_overrides_the_file(tmp_path):
    path = tmp_path / "quarter.toml"
    path.write_text('[grid]\nspeed = [10.0, 20.0]\n')
    args = _parse(["sweep", str(path), "--vehicle", "full", "--dry-run"])
    assert cmd_sweep(args) == 0
    args = _parse(["sweep", str(path), "--vehicle", "full", "--fmi", "3", "--out",
                   str(tmp_path / "out")])
    with pytest.raises(ConfigurationError, match="--fmi 3 needs --fmus native"):
        cmd_sweep(args)
    assert not (tmp_path / "out" / "runs.csv").exists()


# -- running: Dask, a process pool, one run in this process --------------------------------

@pytest.fixture(scope="module")
def native_dir(tmp_path_factory, native_fmus, native_vehicle_fmu):
    """A ``--fmu-dir`` whose ``native/`` holds the native controllers and vehicle."""
    root = tmp_path_factory.mktemp("vehicle_sweep_fmus")
    (root / "native").mkdir()
    for name, path in {**native_fmus, "VehicleRidePlant": native_vehicle_fmu}.items():
        (root / "native" / f"{name}.fmu").symlink_to(path)
    return root


@pytest.mark.integration
def test_a_vehicle_sweep_on_dask_writes_the_vehicles_columns_and_plot(tmp_path, native_dir,
                                                                     capsys):
    out = tmp_path / "out"
    args = _parse(["sweep", "--vehicle", "full", "--grid", "controller=passive,ft", "--grid",
                   "speed=10,20", "--set", "stop_time=1", "--workers", "2", "--fmus", "native",
                   "--fmu-dir", str(native_dir), "--out", str(out), "--no-progress"])
    assert cmd_sweep(args) == 0, capsys.readouterr().err
    assert "4 runs on 2 worker(s)" in capsys.readouterr().out
    with open(out / "runs.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header[:3] == ["run", "controller", "speed"]
    for name in ("vibration_total_value", "heave_acceleration_wk_rms", "roll_peak",
                 "pr2_satisfied", "tire_load_ratio_peak_rr", "suspension_stroke_peak_fl",
                 "pr3_satisfied_rl", "body_acceleration_wk_rms_fr"):
        assert name in header, name
    assert "body_acceleration_wk_rms" not in header  # the quarter car's, not the vehicle's
    rows = _read_csv(out / "runs.csv")
    assert [(r["controller"], r["speed"]) for r in rows] == [
        ("passive", "10"), ("passive", "20"), ("ft", "10"), ("ft", "20")]
    assert all(r["error"] == "" and r["success"] == "true" for r in rows)
    for row in rows:
        a_v = math.hypot(float(row["heave_acceleration_wk_rms"]),
                         R_PITCH * float(row["pitch_acceleration_we_rms"]),
                         R_ROLL * float(row["roll_acceleration_we_rms"]))
        assert float(row["vibration_total_value"]) == pytest.approx(a_v, rel=1e-12)
        assert float(row["roll_peak"]) == 0.0  # the bump on both tracks: no roll
        assert row["suspension_stroke_peak_fl"] == row["suspension_stroke_peak_fr"]
        force = [float(row[f"actuator_force_peak_{c}"]) for c in CORNERS]
        assert (max(force) == 0.0) == (row["controller"] == "passive"), force
    assert rows[0]["vibration_total_value"] != rows[2]["vibration_total_value"]
    info = json.loads((out / "sweep.json").read_text())
    assert info["spec"]["vehicle"] == "full" and info["failed"] == 0
    assert (out / "sweep.png").stat().st_size > 10_000

    # The last run again, as a process pool's task would run it (the run sent through
    # pickle), and by run_vehicle itself: the same figures, bitwise. (The pool and Dask
    # rates of vehicle runs: benchmarks/sweep_throughput.py --vehicle full.)
    run = pickle.loads(pickle.dumps(expand(spec_from_dict(info["spec"]))[3]))
    assert run.kind is FULL_VEHICLE and run.point.controller == "ft"
    fmus = {"VehicleRidePlant": native_dir / "native" / "VehicleRidePlant.fmu",
            "SuspensionController": native_dir / "native" / "SuspensionController.fmu"}
    record = execute_run(run, fmus)
    assert record["error"] == ""
    for name in ("vibration_total_value", "tire_load_ratio_peak_rl", "actuator_force_rms_fr"):
        assert repr(record["metrics"][name]) == rows[3][name], name
    here = run_vehicle(fmus, controller="ft", speed=20.0, stop_time=1.0, keep_in_memory=False)
    flat = flat_vehicle_metrics(here.metrics)
    assert set(flat) - {"message"} == set(metric_names(FULL_VEHICLE))
    assert flat["vibration_total_value"] == record["metrics"]["vibration_total_value"]
