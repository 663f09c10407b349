"""Reliability: the FMUs and the master against ../shared/guides/fmi-reliability-checklist.md.

Each test names the checklist item it covers. The FMUs are driven through
fmpy's ``FMU2Slave`` directly where the master would hide the call sequence.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from cosim.engine.experiment import ControllerFMU, Experiment
from cosim.engine.master import run
from cosim.engine.results import read_csv
from cosim.errors import ConfigurationError
from cosim.roads import BumpRoad, FlatRoad

pytestmark = pytest.mark.integration

#: fmi2Fatal: what a pythonfmu slave returns for a refused call (it cannot return fmi2Error).
FATAL = 4


class Driver:
    """An FMU extracted once, instantiated as often as needed, with names resolved."""

    def __init__(self, path):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.valueReference for v in self.md.modelVariables
                        if v.causality == "output"]

    def new(self, name="inst", init=True, **params):
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        fmu.messages = []
        fmu.instantiate(loggingOn=True)
        if init:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for key, value in params.items():
                setter = fmu.setString if isinstance(value, str) else fmu.setReal
                setter([self.vr[key]], [value])
            fmu.exitInitializationMode()
        return fmu


def _rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return math.nan


@pytest.fixture(scope="module")
def plant(plant_fmu):
    return Driver(plant_fmu)


@pytest.fixture(scope="module")
def controller(controller_fmu):
    return Driver(controller_fmu)


def _drive_plant(driver, fmu, k0, n, h=1e-3):
    """n steps of a sinusoidal force from step k0; the outputs after each step."""
    out = []
    vr_in = [driver.vr[n_] for n_ in ("actuator_force", "road_height", "road_velocity")]
    for k in range(k0, k0 + n):
        fmu.setReal(vr_in, [500.0 * math.sin(0.01 * k), 0.01, 0.0])
        fmu.doStep(k * h, h)
        out.append(fmu.getReal(driver.outputs))
    return out


def _drive_controller(driver, fmu, k0, n, h=1e-3):
    out = []
    vr_in = [driver.vr[n_] for n_ in ("body_displacement", "body_velocity", "body_acceleration")]
    for k in range(k0, k0 + n):
        fmu.setReal(vr_in, [0.05 * math.cos(0.02 * k), -0.1 * math.sin(0.02 * k),
                            0.3 * math.sin(0.05 * k)])
        fmu.doStep(k * h, h)
        out.append(fmu.getReal(driver.outputs))
    return out


# -- loading and lifecycle -------------------------------------------------------------------

@pytest.mark.slow
def test_item6_thousand_lifecycles_in_one_process_with_flat_memory(plant):
    """Item 6: instantiate -> initialise -> 100 steps -> terminate -> free, 1000 times."""
    rss = []
    for i in range(1000):
        fmu = plant.new()
        _drive_plant(plant, fmu, 0, 100)
        fmu.terminate()
        fmu.freeInstance()
        if i in (99, 999):
            rss.append(_rss_mb())
    growth = rss[1] - rss[0]
    print(f"RSS after 100 cycles {rss[0]:.1f} MB, after 1000 {rss[1]:.1f} MB")
    assert growth < 20.0


def test_item6_the_master_leaves_no_temporary_folders(plant_fmu, controller_fmu, tmp_path,
                                                      monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # private: other processes share /tmp

    def ours():
        return set(os.listdir(tmp_path))

    before = ours()
    for _ in range(5):
        run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.01),
            controller=ControllerFMU(controller_fmu, {}))
    run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.01),
        controller=ControllerFMU(controller_fmu, {"kappa": -1.0}))  # a refused run too
    assert ours() - before == set()


def test_item7_two_instances_are_independent(plant):
    a, b = plant.new("a", x1_0=0.06), plant.new("b", x1_0=-0.02)
    ref_a = plant.new("ref_a", x1_0=0.06)
    out_a, out_b = [], []
    for k in range(200):  # interleaved stepping
        out_a += _drive_plant(plant, a, k, 1)
        out_b += _drive_plant(plant, b, k, 1)
    assert out_a == _drive_plant(plant, ref_a, 0, 200)
    assert out_a != out_b
    for fmu in (a, b, ref_a):
        fmu.terminate()
        fmu.freeInstance()


def test_item8_reset_behaves_like_a_fresh_instance(controller):
    fresh = controller.new("fresh")
    expected = _drive_controller(controller, fresh, 0, 300)
    used = controller.new("used")
    _drive_controller(controller, used, 0, 123)
    used.reset()
    used.setupExperiment(startTime=0.0)
    used.enterInitializationMode()
    used.exitInitializationMode()
    assert _drive_controller(controller, used, 0, 300) == expected
    for fmu in (fresh, used):
        fmu.terminate()
        fmu.freeInstance()


def test_item9_free_without_initialising_or_terminating(plant, controller):
    for driver in (plant, controller):
        driver.new(init=False).freeInstance()
        fmu = driver.new()
        fmu.doStep(0.0, 1e-3)
        fmu.freeInstance()


# -- calling sequence --------------------------------------------------------------------------

def test_item10_illegal_calls_are_refused_with_a_message(plant, caplog):
    fmu = plant.new(init=False)
    fmu.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException) as info:  # before exitInitializationMode
        fmu.doStep(0.0, 1e-3)
    assert info.value.status == FATAL  # pythonfmu's closest status to fmi2Error
    fmu.freeInstance()  # safe after Fatal (fmu_common.slave.pin_for_fatal)

    for t, h in ((0.5, 1e-3), (1e-3, 0.0), (1e-3, -1e-3), (1e-3, float("nan"))):
        fmu = plant.new()
        fmu.doStep(0.0, 1e-3)
        with pytest.raises(FMICallException) as info:
            fmu.doStep(t, h)
        assert info.value.status == FATAL
        fmu.freeInstance()

    fmu = plant.new()
    fmu.terminate()
    fmu.terminate()  # logged as an Error; pythonfmu cannot return fmi2Error from terminate
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 1e-3)
    fmu.freeInstance()


def test_item11_the_masters_call_sequence_is_legal(plant_fmu, controller_fmu, monkeypatch):
    """Item 11: no get after a set without a step in between; parameters only in init."""
    from cosim.engine import fmu_instance

    calls = []
    for name in ("setReal", "getReal", "doStep", "exitInitializationMode", "setString",
                 "setBoolean", "setInteger"):
        original = getattr(FMU2Slave, name)

        def spy(self, *args, _name=name, _orig=original):
            calls.append((self.instanceName, _name))
            return _orig(self, *args)

        monkeypatch.setattr(FMU2Slave, name, spy)
    run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.05),
        controller=ControllerFMU(controller_fmu, {"law": "ft"}))
    assert fmu_instance.FMU2Slave is FMU2Slave
    for inst in ("plant", "controller"):
        seq = [c for i, c in calls if i == inst]
        init_end = seq.index("exitInitializationMode")
        assert "setString" not in seq[init_end:] and "setBoolean" not in seq[init_end:]
        state = "stepped"
        for call in seq[init_end + 1:]:
            if call == "setReal":
                state = "set"
            elif call == "getReal":
                assert state != "set", f"{inst}: getReal after setReal without doStep"
            elif call == "doStep":
                state = "stepped"


# -- bad inputs --------------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_item12_non_finite_inputs_are_discarded_and_outputs_held(plant, controller, bad):
    fmu = controller.new()
    _drive_controller(controller, fmu, 0, 50)
    before = fmu.getReal(controller.outputs)
    fmu.setReal([controller.vr["body_acceleration"]], [bad])
    with pytest.raises(FMICallException) as info:
        fmu.doStep(50e-3, 1e-3)
    assert info.value.status == 2
    after = fmu.getReal(controller.outputs)
    assert after == before and all(math.isfinite(v) for v in after)
    fmu.freeInstance()

    fmu = plant.new()
    fmu.setReal([plant.vr["road_height"]], [bad])
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 1e-3)
    assert all(math.isfinite(v) for v in fmu.getReal(plant.outputs))
    fmu.freeInstance()


@pytest.mark.parametrize("name,value", [("m_s", 0.0), ("m_u", -60.0), ("k_t", float("nan")),
                                        ("b_s", -1.0), ("k_s", float("inf")),
                                        ("max_internal_step", 0.0)])
def test_item13_plant_parameters_out_of_range_are_refused(plant_fmu, name, value):
    result = run(plant_fmu, Experiment(road=FlatRoad(), stop_time=0.01),
                 plant_parameters={name: value})
    assert not result.success
    assert f"{name} = {value!r}" in result.message
    assert "exitInitializationMode" in result.message


def test_item14_hostile_log_text_does_not_crash_the_host(plant_fmu, controller_fmu):
    hostile = "%s%n%d #ü€ " * 400  # printf directives, '#', non-ASCII, > 2 kB
    result = run(plant_fmu, Experiment(road=FlatRoad(), stop_time=0.01),
                 controller=ControllerFMU(controller_fmu, {"law": hostile}))
    assert not result.success
    assert "law = '%s%n%d #ü€" in result.message
    assert "(message truncated)" in result.message


@pytest.mark.parametrize("h", [1e-5, 0.1])
def test_item15_extreme_step_sizes(plant_fmu, h):
    """Item 15: no crash; the plant's error against a fine reference grows smoothly with h."""
    stop = 0.2 if h < 1e-4 else 5.0
    result = run(plant_fmu, Experiment(road=BumpRoad(), stop_time=stop, step=h, delay=0.0))
    fine = run(plant_fmu, Experiment(road=BumpRoad(), stop_time=stop, step=1e-4, delay=0.0))
    assert result.success and fine.success
    x_fine = np.interp(result.time, fine.time, fine["body_displacement"])
    error = np.max(np.abs(result["body_displacement"] - x_fine))
    print(f"h = {h:g} s: max |x1 - x1(h = 1e-4 s)| = {error:.3g} m")
    # The road sampled at h = 0.1 s cuts the 0.4 s bump into 4 segments: centimetres, not more.
    assert error < (1e-7 if h < 1e-4 else 0.03)


# -- state ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("which", ["plant", "controller"])
def test_item16_get_set_state_continues_bitwise(plant, controller, which):
    driver, drive = (plant, _drive_plant) if which == "plant" else (controller, _drive_controller)
    fmu = driver.new()
    drive(driver, fmu, 0, 137)
    state = fmu.getFMUstate()
    first = drive(driver, fmu, 137, 250)
    fmu.setFMUstate(state)
    second = drive(driver, fmu, 137, 250)
    assert first == second
    fmu.freeFMUstate(state)
    fmu.freeInstance()


_CONTINUE = """
import json, math, sys
sys.path.insert(0, {tests!r})
from test_reliability import Driver, _drive_controller
d = Driver({path!r})
fmu = d.new()
state = fmu.deSerializeFMUstate(open({blob!r}, "rb").read())
fmu.setFMUstate(state)
print(json.dumps(_drive_controller(d, fmu, 137, 250)))
"""


def test_item17_serialized_state_continues_in_a_new_process(controller, controller_fmu,
                                                            tmp_path):
    fmu = controller.new()
    _drive_controller(controller, fmu, 0, 137)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    expected = _drive_controller(controller, fmu, 137, 250)
    fmu.freeInstance()
    (tmp_path / "state.bin").write_bytes(bytes(blob))
    code = _CONTINUE.format(tests=os.path.dirname(__file__), path=str(controller_fmu),
                            blob=str(tmp_path / "state.bin"))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=tempfile.gettempdir())
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == expected


@pytest.mark.slow
def test_item18_many_state_cycles_keep_memory_flat(controller):
    fmu = controller.new()
    _drive_controller(controller, fmu, 0, 50)
    rss = []
    for i in range(10_000):
        state = fmu.getFMUstate()
        fmu.freeFMUstate(state)
        if i in (999, 9999):
            rss.append(_rss_mb())
    print(f"RSS after 1000 state cycles {rss[0]:.1f} MB, after 10000 {rss[1]:.1f} MB")
    assert rss[1] - rss[0] < 20.0
    fmu.freeInstance()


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
                 plant_parameters={"fault_time": 0.5, "fault_mode": mode}, csv_path=csv_path)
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
    fmu_dir = str(next(iter(fmus.values())).parent)
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--set", "kappa=0",
                           "--fmu-dir", fmu_dir, "--out", "out"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "kappa = 0" in proc.stderr
    assert "Traceback" not in proc.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["success"] is False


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
        code = (f"from cosim.engine.experiment import Experiment\nfrom cosim.engine.master import run\nfrom cosim.roads import make_road\n"
                f"import resource\n"
                f"r = run({str(plant_fmu)!r}, Experiment(road=make_road('iso8608-C', "
                f"duration={stop}), stop_time={stop}), csv_path={str(tmp_path / 'r.csv')!r}, "
                f"keep_in_memory=False)\nassert r.success and r.metadata['rows'] == "
                f"{round(stop * 1000) + 1}\n"
                f"print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        peaks.append(int(proc.stdout.split()[-1]) / 1024)
    print(f"peak RSS: 6 s run {peaks[0]:.1f} MB, 60 s run {peaks[1]:.1f} MB")
    assert peaks[1] < peaks[0] + 15.0


def test_item12_an_overflow_inside_the_controller_step_is_discarded(controller):
    """Finite but absurd sensor values (1e306) overflow inside the step: the step is
    discarded and the last finite force command is held."""
    fmu = controller.new()
    _drive_controller(controller, fmu, 0, 20)
    before = fmu.getReal(controller.outputs)
    vr_in = [controller.vr[n] for n in ("body_displacement", "body_velocity",
                                         "body_acceleration")]
    fmu.setReal(vr_in, [1e306, 1e306, 1e306])
    with pytest.raises(FMICallException) as info:
        fmu.doStep(20e-3, 1e-3)
    assert info.value.status == 2
    after = fmu.getReal(controller.outputs)
    assert after == before and all(math.isfinite(v) for v in after)
    fmu.freeInstance()
