"""Reliability: the FMUs and the master against ../shared/guides/fmi-reliability-checklist.md
(items 12-18: bad inputs, state).

Each test names the checklist item it covers. The FMUs are driven through
fmpy's ``FMU2Slave`` directly where the master would hide the call sequence.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from support.driver import drive_controller, drive_plant, rss_mb
from support.paths import SUPPORT

from cosim.engine.experiment import ControllerFMU, Experiment
from cosim.engine.master import run
from cosim.roads import BumpRoad, FlatRoad

pytestmark = pytest.mark.integration


# -- bad inputs --------------------------------------------------------------------------------

def _assert_step_discarded_outputs_held(controller, steps: int, names, values) -> None:
    """After ``steps`` steps, the sensor inputs ``names`` set to ``values``: the next step
    returns fmi2Discard and every output keeps its (finite) value."""
    fmu = controller.new()
    drive_controller(controller, fmu, 0, steps)
    before = fmu.getReal(controller.outputs)
    fmu.setReal([controller.vr[n] for n in names], values)
    with pytest.raises(FMICallException) as info:
        fmu.doStep(steps * 1e-3, 1e-3)
    assert info.value.status == 2
    after = fmu.getReal(controller.outputs)
    assert after == before and all(math.isfinite(v) for v in after)
    fmu.freeInstance()


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_item12_non_finite_inputs_are_discarded_and_outputs_held(plant, controller, bad):
    _assert_step_discarded_outputs_held(controller, 50, ["body_acceleration"], [bad])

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
    driver, drive = (plant, drive_plant) if which == "plant" else (controller, drive_controller)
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
sys.path.insert(0, {support!r})
from driver import Driver, drive_controller
d = Driver({path!r}, {unzipped!r})
fmu = d.new()
state = fmu.deSerializeFMUstate(open({blob!r}, "rb").read())
fmu.setFMUstate(state)
print(json.dumps(drive_controller(d, fmu, 137, 250)))
"""


def test_item17_serialized_state_continues_in_a_new_process(controller, controller_fmu,
                                                            tmp_path):
    fmu = controller.new()
    drive_controller(controller, fmu, 0, 137)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    expected = drive_controller(controller, fmu, 137, 250)
    fmu.freeInstance()
    (tmp_path / "state.bin").write_bytes(bytes(blob))
    code = _CONTINUE.format(support=str(SUPPORT), path=str(controller_fmu),
                            blob=str(tmp_path / "state.bin"), unzipped=str(tmp_path / "fmu"))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=tempfile.gettempdir())
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == expected


@pytest.mark.slow
def test_item18_many_state_cycles_keep_memory_flat(controller):
    fmu = controller.new()
    drive_controller(controller, fmu, 0, 50)
    rss = []
    for i in range(10_000):
        state = fmu.getFMUstate()
        fmu.freeFMUstate(state)
        if i in (999, 9999):
            rss.append(rss_mb())
    print(f"RSS after 1000 state cycles {rss[0]:.1f} MB, after 10000 {rss[1]:.1f} MB")
    assert rss[1] - rss[0] < 20.0
    fmu.freeInstance()




def test_item12_an_overflow_inside_the_controller_step_is_discarded(controller):
    """Finite but absurd sensor values (1e306) overflow inside the step: the step is
    discarded and the last finite force command is held."""
    _assert_step_discarded_outputs_held(
        controller, 20, ["body_displacement", "body_velocity", "body_acceleration"],
        [1e306, 1e306, 1e306])
