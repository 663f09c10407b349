"""The ``cosim`` command: a fresh process outside the repository, and user mistakes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration


def _cosim(args, cwd):
    return subprocess.run([sys.executable, "-m", "cosim", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_run_in_a_fresh_process_outside_the_repository(tmp_path, fmus):
    """Checklist 5: the built FMUs run in a new process whose working directory is not the repo."""
    fmu_dir = next(iter(fmus.values())).parent
    proc = _cosim(["run", "--stop-time", "1", "--out", "result", "--fmu-dir", str(fmu_dir)],
                  cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((tmp_path / "result" / "metrics.json").read_text())
    for key in ("body_displacement_rms", "body_displacement_peak", "body_acceleration_rms",
                "body_acceleration_peak", "suspension_stroke_peak", "tire_load_ratio_peak",
                "actuator_force_rms", "actuator_force_peak", "diverged"):
        assert key in metrics
    assert metrics["diverged"] is False
    assert metrics["body_displacement_peak"] >= 0.06  # starts at x1(0) = 0.06 m
    header = (tmp_path / "result" / "result.csv").read_text().splitlines()[0]
    names = [n.strip('"') for n in header.split(",")]
    assert names[0] == "time"
    for name in ("body_displacement", "body_velocity", "body_acceleration", "wheel_displacement",
                 "wheel_velocity", "suspension_stroke", "tire_force", "tire_load_ratio",
                 "road_height", "road_velocity", "actuator_force", "actuator_force_delayed"):
        assert name in names
    assert "body displacement" in proc.stdout


def test_build_command(tmp_path):
    proc = _cosim(["build", "--out", "fmus"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "fmus" / "QuarterCarPlant.fmu").is_file()


@pytest.mark.parametrize("args,fragment", [
    (["run", "--road", "cobblestones"], "Unknown road 'cobblestones'"),
    (["run", "--step", "-0.001"], "must be a finite number > 0"),
    (["run", "--delay", "-0.01"], "must be a finite number >= 0"),
    (["run", "--road", "bad.csv"], "bad.csv:3: non-finite"),
    (["run", "--road", "missing.csv"], "does not exist"),
    (["run", "--stop-time", "1.0005", "--step", "0.001"], "whole number of steps"),
    (["run", "--fmu-dir", "nowhere"], "not found"),
])
def test_user_mistakes_give_a_clear_error_and_no_traceback(tmp_path, args, fragment):
    (tmp_path / "bad.csv").write_text("time [s],height [m]\n0,0\n1,nan\n")
    proc = _cosim(args, cwd=tmp_path)
    assert proc.returncode == 2
    assert fragment in proc.stderr
    assert "Traceback" not in proc.stderr
