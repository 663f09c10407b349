"""Parameter sweeps: the specification format, the tables and plots, and runs on Dask
(a local cluster, and a real scheduler and worker started as separate processes)."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.paths import REPO

from cosim.cli.sweep import add_parser, cmd_sweep, spec_with_options
from cosim.engine.point import POINT_FMUS, RunPoint
from cosim.sweep.checks import validate
from cosim.sweep.execute import execute_run
from cosim.sweep.spec import SweepRun, SweepSpecError, expand, load_spec, spec_from_dict

#: Bounded waits for the scheduler and worker processes [s].
PROCESS_START_TIMEOUT = 60.0
PROCESS_STOP_TIMEOUT = 15.0


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _write(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- the specification format -------------------------------------------------------------

def test_toml_grid_zip_and_ranges_expand_in_order(tmp_path):
    spec = load_spec(_write(tmp_path, """
title = "demo"
[run]
road = "iso8608-C"
stop_time = 0.5
Gamma = 80.0
"plant.k_t" = 200000.0
[grid]
delay = { start = 0.0, stop = 0.3, step = 0.1 }
seed = { start = 0, stop = 2 }
[zip]
controller = ["ft", "nocomp"]
L = [0.06, 0.0]
[plot]
x = "delay"
y = "seed"
[summary]
over = ["seed"]
"""))
    assert spec.grid["delay"] == (0.0, 0.1, 0.2, 0.3)  # rounded: not 0.30000000000000004
    assert spec.grid["seed"] == (0, 1, 2)
    assert spec.n_runs == 4 * 3 * 2
    assert spec.swept == ["delay", "seed", "controller", "L"]
    validate(spec)
    runs = expand(spec)
    assert len(runs) == 24
    first, second, last = runs[0], runs[1], runs[-1]
    first, second, last = first.point, second.point, last.point
    assert (first.delay, first.seed, first.controller) == (0.0, 0, "ft")
    assert (second.delay, second.seed, second.controller) == (0.0, 0, "nocomp")
    assert dict(second.parameters) == {"Gamma": 80.0, "L": 0.0}
    assert dict(first.plant_parameters) == {"k_t": 200000.0}
    assert (last.delay, last.seed, last.controller, last.road) == (0.3, 2, "nocomp", "iso8608-C")
    assert [r.index for r in runs] == list(range(24))


def test_linspace_range_and_defaults():
    spec = spec_from_dict({"grid": {"speed": {"start": 5.0, "stop": 25.0, "num": 5}}})
    validate(spec)
    runs = expand(spec)
    assert [r.point.speed for r in runs] == [5.0, 10.0, 15.0, 20.0, 25.0]
    run = runs[0].point
    assert (run.road, run.controller, run.delay, run.seed, run.stop_time, run.step) == \
        ("bump", "ft", 0.04, None, 5.0, 0.001)


def test_command_line_options_add_to_and_override_a_file(tmp_path):
    base = load_spec(_write(tmp_path, '[run]\nstop_time = 0.5\n[grid]\ndelay = [0.0, 0.04]\n'))
    spec = spec_with_options(base, sets=["delay=0.02", "road=iso8608-C"],
                             grids=["seed=0:3", "speed=10:20:5"], zips=["controller=ft,nocomp"],
                             metric="suspension_stroke_peak", summary_over=["seed"])
    assert spec.fixed == {"stop_time": 0.5, "delay": 0.02, "road": "iso8608-C"}
    assert "delay" not in spec.grid
    assert spec.grid == {"seed": (0, 1, 2, 3), "speed": (10, 15, 20)}
    assert spec.zipped == {"controller": ("ft", "nocomp")}
    assert spec.plot.metric == "suspension_stroke_peak"
    assert spec.summary.over == ("seed",)
    validate(spec)
    assert spec.n_runs == 4 * 3 * 2


def test_cli_values_are_typed():
    spec = spec_with_options(None, sets=["law=emod", "delay_compensation=false", "Gamma=80",
                                         "L=0.06"])
    assert spec.fixed == {"law": "emod", "delay_compensation": False, "Gamma": 80, "L": 0.06}
    assert isinstance(spec.fixed["Gamma"], int) and isinstance(spec.fixed["L"], float)


def test_structural_problems_are_all_reported_at_once(tmp_path):
    path = _write(tmp_path, """
title = 3
colour = "red"
[run]
delay = [0.0, 0.01]
[grid]
speed = { start = 5, stop = 12, step = 5 }
seed = []
[zip]
controller = ["ft", "nocomp"]
Gamma = [80.0]
[plot]
size = 3
""")
    with pytest.raises(SweepSpecError) as info:
        load_spec(path)
    error = info.value
    assert isinstance(error, ValueError)
    assert str(path) in str(error)
    assert len(error.problems) == 7, error.problems
    text = str(error)
    for needle in ("colour", "title must be a string", "run.delay", "grid.speed",
                   "grid.seed", "same length", "plot.size"):
        assert needle in text


def test_value_problems_are_all_reported_before_any_run():
    spec = spec_from_dict({
        "run": {"road": "iso8608-Z", "stop_time": 0.5005},
        "grid": {"delay": [0.0, -0.01], "controller": ["ft", "fast"], "seed": [0, 1.5]},
        "plot": {"metric": "comfort", "x": "speed"},
        "summary": {"over": ["road"]},
    })
    with pytest.raises(SweepSpecError) as info:
        validate(spec)
    problems = info.value.problems
    assert len(problems) == 8, problems
    text = " ".join(problems)
    for needle in ("'iso8608-Z'", "'fast'", "got -0.01", "got 1.5", "0.5005 s is not a whole",
                   "'comfort'", "plot.x = 'speed'", "summary.over names 'road'"):
        assert needle in text


def test_a_key_in_two_sections_and_bad_toml_are_refused(tmp_path):
    with pytest.raises(SweepSpecError, match="'delay' is set in more than one section"):
        spec_from_dict({"run": {"delay": 0.0}, "grid": {"delay": [0.0, 0.01]}})
    with pytest.raises(SweepSpecError, match="not valid TOML"):
        load_spec(_write(tmp_path, "[grid\ndelay = 1\n"))
    with pytest.raises(SweepSpecError, match="does not exist"):
        load_spec(tmp_path / "missing.toml")
    with pytest.raises(SweepSpecError, match="--grid expects NAME=VALUE"):
        spec_with_options(None, grids=["delay"])


def test_example_specs_are_valid():
    examples = REPO / "examples"
    paths = sorted(examples.glob("*.toml"))
    assert len(paths) >= 2
    for path in paths:
        spec = load_spec(path)
        validate(spec)
        assert spec.n_runs > 1


# -- running on Dask ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def sweep_fmus(fmus):
    """The FMUs a sweep runs: the session's, built from source into a temporary folder."""
    return {name: fmus[name] for name in POINT_FMUS}


def _parse(argv):
    parser = argparse.ArgumentParser(prog="cosim")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    return parser.parse_args(argv)


def test_a_bad_spec_is_refused_before_the_fmus_are_even_looked_for(tmp_path):
    args = _parse(["sweep", "--grid", "delay=0,-0.02", "--set", "controller=fast",
                   "--fmu-dir", str(tmp_path / "no_fmus_here"), "--out", str(tmp_path / "out")])
    with pytest.raises(SweepSpecError) as info:
        cmd_sweep(args)
    assert len(info.value.problems) == 2
    assert not (tmp_path / "out").exists()


def test_dry_run_lists_the_runs(tmp_path, capsys):
    args = _parse(["sweep", "--grid", "delay=0,0.02", "--zip", "controller=ft,nocomp",
                   "--zip", "Gamma=80,30", "--dry-run", "--out", str(tmp_path / "out")])
    assert cmd_sweep(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "4 runs; swept: delay, controller, Gamma"
    assert out[1:] == ["  0: delay=0, controller=ft, Gamma=80",
                       "  1: delay=0, controller=nocomp, Gamma=30",
                       "  2: delay=0.02, controller=ft, Gamma=80",
                       "  3: delay=0.02, controller=nocomp, Gamma=30"]
    assert not (tmp_path / "out").exists()


def test_fmu_parameters_are_checked_before_any_fmu_is_built():
    """Names (with the closest parameter names), types, ranges, the FMU's own checks and
    contradictions with the controller: every problem at once, no FMU needed."""
    spec = spec_from_dict({"run": {"Gamm": 3.0, "plant.k_x": 1.0, "k_s": "soft",
                                   "plant.m_s": 320.0, "kappa": 0.0},
                           "grid": {"Gamma": [80.0, -1.0]},
                           "zip": {"controller": ["ft", "emod"], "law": ["ft", "ft"]}})
    with pytest.raises(SweepSpecError) as info:
        validate(spec)
    text = str(info.value)
    assert len(info.value.problems) == 6, info.value.problems
    assert "Gamm is not a parameter of the controller ft, emod (SuspensionController); did " \
           "you mean Gamma?" in text
    assert "plant.k_x is not a parameter of the plant" in text and "plant.k_s" in text
    assert "k_s is a number (Real); 'soft' is not." in text
    assert "Gamma = -1.0 1/s2 is out of range" in text
    assert "Parameter kappa = 0.0 is out of range" in text  # the controller's own check
    assert "The controller emod sets law = 'emod'; the setting law = 'ft' contradicts it" in text


@pytest.mark.integration
def test_execute_run_records_a_refused_parameter_and_completes_a_good_run(sweep_fmus):
    base = dict(road="iso8608-C", controller="ft", delay=0.02, speed=15.0, seed=1,
                stop_time=0.5, step=0.001)

    def point(**kw):
        return RunPoint(**{**base, **kw})

    good = execute_run(SweepRun(0, point(parameters=(("Gamma", 80.0),))), sweep_fmus)
    bad = execute_run(SweepRun(1, point(parameters=(("Gamma", -1.0),))), sweep_fmus)
    assert good["error"] == ""
    assert good["metrics"]["success"] and good["metrics"]["end_time"] == pytest.approx(0.5)
    assert math.isfinite(good["metrics"]["body_acceleration_wk_rms"])
    assert "Gamma" in bad["error"] and "out of range" in bad["error"]
    other_seed = execute_run(SweepRun(2, point(seed=2, parameters=(("Gamma", 80.0),))),
                             sweep_fmus)
    assert other_seed["metrics"]["body_acceleration_wk_rms"] != \
        good["metrics"]["body_acceleration_wk_rms"]


@pytest.mark.integration
def test_sweep_on_a_local_cluster_records_failures_and_goes_on(sweep_fmus, tmp_path, capsys):
    fmu_dir = Path(sweep_fmus["QuarterCarPlant"]).parent
    out = tmp_path / "out"
    args = _parse(["sweep", "--set", "stop_time=0.5", "--set", "road=iso8608-C",
                   "--grid", "delay=0,0.04", "--zip", "k_s=100,1e200", "--zip", "seed=3,4",
                   "--workers", "2", "--fmu-dir", str(fmu_dir), "--out", str(out),
                   "--no-progress"])
    assert cmd_sweep(args) == 1  # some runs failed: k_s = 1e200 overflows in the first steps
    rows = _read_csv(out / "runs.csv")
    assert len(rows) == 4
    assert [(r["delay"], r["k_s"], r["seed"]) for r in rows] == [
        ("0", "100", "3"), ("0", "1e+200", "4"), ("0.04", "100", "3"), ("0.04", "1e+200", "4")]
    failed = [r for r in rows if r["error"]]
    assert [r["k_s"] for r in failed] == ["1e+200", "1e+200"]
    # the plant or the controller, whichever met the overflow first, discarded its step
    assert all("doStep returned Discard" in r["error"] and (
        "would not be finite" in r["error"] or "non-finite value" in r["error"])
        for r in failed), [r["error"] for r in failed]
    ok = [r for r in rows if not r["error"]]
    assert all(float(r["body_acceleration_wk_rms"]) > 0 for r in ok)
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in rows)
    info = json.loads((out / "sweep.json").read_text())
    assert (info["runs"], info["failed"], info["workers"]) == (4, 2, 2)
    assert (out / "sweep.png").stat().st_size > 10_000
    assert "4 runs on 2 worker(s)" in capsys.readouterr().out


def _start(argv, log):
    return subprocess.Popen([sys.executable, "-m", *argv], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(proc):
    """Stop a process this test started, and its children (its own process group)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(PROCESS_STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(PROCESS_STOP_TIMEOUT)


def _wait_for(predicate, what, procs):
    deadline = time.monotonic() + PROCESS_START_TIMEOUT
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        dead = [p for p in procs if p.poll() is not None]
        if dead:
            raise AssertionError(f"{what}: a Dask process exited with {dead[0].returncode}")
        time.sleep(0.2)
    raise AssertionError(f"{what} within {PROCESS_START_TIMEOUT:g} s")


@pytest.mark.integration
def test_sweep_through_a_separate_scheduler_and_worker(sweep_fmus, tmp_path, capsys):
    from distributed import Client

    scheduler_file = tmp_path / "scheduler.json"
    logs = tmp_path / "dask.log"
    procs = []
    with logs.open("w") as log:
        try:
            procs.append(_start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                 "--port", "0", "--no-dashboard", "--scheduler-file",
                                 str(scheduler_file)], log))

            def address():
                if scheduler_file.is_file():
                    try:
                        return json.loads(scheduler_file.read_text())["address"]
                    except (ValueError, KeyError):
                        return None
                return None

            addr = _wait_for(address, "the scheduler wrote its address", procs)
            assert addr.startswith("tcp://127.0.0.1:")
            procs.append(_start(["distributed.cli.dask_worker", addr, "--nthreads", "1",
                                 "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard",
                                 "--local-directory", str(tmp_path / "worker"),
                                 "--death-timeout", str(PROCESS_START_TIMEOUT)], log))
            with Client(addr, timeout=PROCESS_START_TIMEOUT) as client:
                client.wait_for_workers(1, timeout=PROCESS_START_TIMEOUT)
                workers = list(client.scheduler_info()["workers"])
            fmu_dir = Path(sweep_fmus["QuarterCarPlant"]).parent
            out = tmp_path / "out"
            args = _parse(["sweep", "--set", "stop_time=0.5", "--grid", "delay=0,0.02",
                           "--grid", "controller=ft,nocomp", "--scheduler", addr,
                           "--fmu-dir", str(fmu_dir), "--out", str(out), "--no-progress"])
            assert cmd_sweep(args) == 0
            cached = sorted(p.name for p in (tmp_path / "worker").rglob("cosim-fmus/*/*.fmu"))
            assert cached == ["QuarterCarPlant.fmu", "SuspensionController.fmu"]
        finally:
            for proc in reversed(procs):
                _stop(proc)
    rows = _read_csv(out / "runs.csv")
    assert len(rows) == 4
    assert all(r["error"] == "" for r in rows)
    assert {r["worker"] for r in rows} == set(workers)  # every run on the external worker
    assert [(r["delay"], r["controller"]) for r in rows] == [
        ("0", "ft"), ("0", "nocomp"), ("0.02", "ft"), ("0.02", "nocomp")]
    assert all(float(r["body_acceleration_wk_rms"]) > 0 for r in rows)
    info = json.loads((out / "sweep.json").read_text())
    assert info["scheduler"] == addr and info["workers"] == 1
    assert "4 runs on 1 worker(s)" in capsys.readouterr().out
