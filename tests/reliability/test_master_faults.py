"""Reliability: the FMUs and the master against ../shared/guides/fmi-reliability-checklist.md
(items 19 and 25-28: determinism, the master's faults, long drives).

Each test names the checklist item it covers. The FMUs are driven through
fmpy's ``FMU2Slave`` directly where the master would hide the call sequence.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.engine.outputs import csv_file
from cosim.engine.results import read_csv
from cosim.errors import ConfigurationError
from cosim.roads import BumpRoad, FlatRoad

pytestmark = pytest.mark.integration


# -- determinism ---------------------------------------------------------------------------------

def test_item19_bitwise_identical_result_files_across_processes(tmp_path, fmus):
    fmu_dir = str(next(iter(fmus.values())).parent)
    outputs = []
    for name in ("one", "two"):
        proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--road", "iso8608-D",
                               "--stop-time", "2", "--out", name, "--fmu-dir", fmu_dir],
                              cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        outputs.append((tmp_path / name / "result.csv").read_bytes())
    assert outputs[0] == outputs[1]


# -- master faults --------------------------------------------------------------------------------

@pytest.mark.parametrize("mode,fragment", [
    (1, "doStep returned Discard. FMU log: [Error] plant: injected Discard at t = 0.5 s."),
    (2, "RuntimeError: injected exception"),
    (3, "non-finite value of body_displacement"),
])
def test_items25_fault_mid_run_stops_cleanly_and_keeps_the_samples(faulty_plant_fmu, tmp_path,
                                                                   mode, fragment):
    """Item 25: which FMU, at what time, why; every sample so far in a valid file."""
    csv_path = tmp_path / "result.csv"
    result = run(faulty_plant_fmu, Experiment(road=BumpRoad(), stop_time=1.0),
                 plant_parameters={"fault_time": 0.5, "fault_mode": mode},
                 outputs=csv_file(csv_path))
    assert not result.success
    assert fragment in result.message
    if mode != 3:
        assert result.message.startswith("FMU 'plant' failed at t = 0.5 s")
    data = read_csv(csv_path)
    assert data["time"][-1] == pytest.approx(0.5 if mode != 3 else 0.501)
    # The file holds %.16g: equal to the computed values within one unit in the last place.
    np.testing.assert_allclose(data["time"], result.time, rtol=5e-16, atol=0)
    np.testing.assert_allclose(data["body_displacement"][:-1], result["body_displacement"][:-1],
                               rtol=5e-16, atol=0)


_FATAL = """
import sys
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.roads import BumpRoad
for i in range(3):
    r = run({path!r}, Experiment(road=BumpRoad(), stop_time=1.0),
            plant_parameters={{"fault_time": 0.5, "fault_mode": 4}})
    assert not r.success and "Fatal" in r.message and len(r.time) == 501, r.message
import gc; gc.collect()
print("survived")
"""


def test_item25_fatal_fmu_does_not_crash_the_master(faulty_plant_fmu):
    """An exception past every guard gives fmi2Fatal; the master stops, and the process
    survives later runs and garbage collection (the instance is deliberately not freed)."""
    proc = subprocess.run([sys.executable, "-c", _FATAL.format(path=str(faulty_plant_fmu))],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "survived" in proc.stdout


def test_item25_fmu_failure_gives_a_non_zero_exit(tmp_path, fmus):
    """A run that fails inside an FMU (a spring so stiff the controller overflows; the
    value passes every up-front check) exits 1 and still writes what it computed."""
    fmu_dir = str(next(iter(fmus.values())).parent)
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--set", "k_s=1e200",
                           "--fmu-dir", fmu_dir, "--out", "out"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "non-finite value" in proc.stderr
    assert "Traceback" not in proc.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["success"] is False
    assert (tmp_path / "out" / "result.csv").stat().st_size > 0


def test_item26_a_file_that_is_not_an_fmu_is_refused_before_the_run(tmp_path):
    fake = tmp_path / "plant.fmu"
    fake.write_text("not a zip")
    with pytest.raises(ConfigurationError, match="not a readable FMU"):
        run(fake, Experiment(road=FlatRoad(), stop_time=0.1))
    with pytest.raises(ConfigurationError, match="does not exist"):
        run(tmp_path / "missing.fmu", Experiment(road=FlatRoad(), stop_time=0.1))


def test_item27_ctrl_c_leaves_a_complete_readable_result(tmp_path, fmus):
    fmu_dir = str(next(iter(fmus.values())).parent)
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", "--stop-time", "600",
                             "--road", "iso8608-C", "--fmu-dir", fmu_dir, "--out", "out"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        csv_path = tmp_path / "out" / "result.csv"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (
                csv_path.exists() and csv_path.stat().st_size > 2_000_000):
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    data = read_csv(tmp_path / "out" / "result.csv")
    n = len(data["time"])
    assert 1000 < n < 600_001
    np.testing.assert_allclose(np.diff(data["time"]), 1e-3, rtol=1e-6)
    assert all(np.all(np.isfinite(data[c])) for c in ("body_displacement", "actuator_force"))
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["success"] is False and metrics["message"].startswith("interrupted")


def test_peak_memory_does_not_grow_with_the_length_of_a_streamed_run(plant_fmu, tmp_path):
    """Item 28 (short form; benchmarks/long_drive_memory.py runs the hour): a streamed run
    of 60 s holds no more memory than one of 6 s."""
    peaks = []
    for stop in (6.0, 60.0):
        code = (f"from cosim.engine.experiment import Experiment\n"
                f"from cosim.engine.master import run\n"
                f"from cosim.engine.outputs import csv_file\n"
                f"from cosim.roads import make_road\n"
                f"import resource\n"
                f"r = run({str(plant_fmu)!r}, Experiment(road=make_road('iso8608-C', "
                f"duration={stop}), stop_time={stop}), "
                f"outputs=csv_file({str(tmp_path / 'r.csv')!r}), "
                f"keep_in_memory=False)\nassert r.success and r.metadata['rows'] == "
                f"{round(stop * 1000) + 1}\n"
                f"print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        peaks.append(int(proc.stdout.split()[-1]) / 1024)
    print(f"peak RSS: 6 s run {peaks[0]:.1f} MB, 60 s run {peaks[1]:.1f} MB")
    assert peaks[1] < peaks[0] + 15.0
