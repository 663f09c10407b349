"""``cosim run`` and ``cosim export-ssp`` with the baselines."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cosim.cli.main import main
from cosim.interop.ssp import read_parameter_sets

pytestmark = pytest.mark.integration


def _cosim(args, cwd):
    return subprocess.run([sys.executable, "-m", "cosim", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_run_lqr_in_a_fresh_process_outside_the_repository(tmp_path, fmus):
    fmu_dir = fmus["BaselineController"].parent
    proc = _cosim(["run", "--controller", "lqr", "--road", "iso8608-C", "--stop-time", "1",
                   "--out", "result", "--fmu-dir", str(fmu_dir)], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((tmp_path / "result" / "metrics.json").read_text())
    assert metrics["settings"]["controller"]["value"] == "lqr" and metrics["diverged"] is False
    assert metrics["actuator_force_rms"] > 0
    header = (tmp_path / "result" / "result.csv").read_text().splitlines()[0]
    names = [n.strip('"') for n in header.split(",")]
    for name in ("tire_force", "actuator_force", "force_unlimited", "tire_deflection",
                 "predicted_suspension_stroke", "predicted_wheel_velocity"):
        assert name in names
    assert "lqr on ISO 8608 class C" in proc.stdout


@pytest.mark.parametrize("args,fragment", [
    (["--controller", "skyhook", "--set", "Gamma=3"],
     "Gamma is not a parameter of the controller skyhook (BaselineController)"),
    (["--controller", "lqr", "--set", "lqr_q_stroke=1", "--set", "k_stroke=1"], "not both"),
    (["--controller", "lqr", "--set", "lqr_r_force=0"], "lqr_r_force = 0.0 is out of range"),
])
def test_a_bad_baseline_setting_is_a_user_mistake(tmp_path, fmus, capsys, args, fragment):
    fmu_dir = fmus["BaselineController"].parent
    code = main(["run", *args, "--stop-time", "0.01", "--out", str(tmp_path),
                 "--fmu-dir", str(fmu_dir)])
    assert code == 2
    assert fragment in capsys.readouterr().err


def test_export_ssp_with_a_baseline(tmp_path, fmus, capsys):
    out = tmp_path / "sky.ssp"
    assert main(["export-ssp", "--controller", "skyhook", "--set", "c_sky=3000", "--out",
                 str(out), "--stop-time", "0.5", "--fmu-dir",
                 str(fmus["BaselineController"].parent)]) == 0
    params = read_parameter_sets(out)["controller"]
    assert params["law"] == "skyhook" and params["c_sky"] == 3000.0
    assert params["predictor"] is False
    assert "controller (BaselineController)" in capsys.readouterr().out
