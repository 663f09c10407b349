"""The wired master's loop in C (cosim.engine.wired_native, cosim_step_wired of
native/block_loop.c) gives the rows of its Python loop bit for bit, with native FMUs: the
full vehicle with four ft controllers, with a different law and delay per corner, passive;
and where a run stops early (divergence, a failed FMU call, Ctrl-C). The quarter car as
its N = 1 case: tests/native/test_native_loop.py."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.build.vehicle import build_vehicle_fmu
from cosim.engine import native_loop, wired_master, wired_native
from cosim.engine.controllers import make_controller
from cosim.engine.experiment import Experiment
from cosim.engine.wired_master import run_wired
from cosim.engine.wiring import Corner, quarter_car_table, vehicle_table
from cosim.roads import BumpRoad, make_road
from cosim.roads.vehicle import CORNERS, make_vehicle_road

pytestmark = pytest.mark.integration

STEP = 1e-3
#: Rows of a block in these tests: short runs still cross several blocks.
CHUNK = 300


@pytest.fixture(scope="module")
def native(native_fmus, tmp_path_factory):
    if wired_native.wired_kernel() is None:
        pytest.skip("the C loop could not be built here")
    vehicle = build_vehicle_fmu(tmp_path_factory.mktemp("vehicle"), "native")
    return {**native_fmus, "VehicleRidePlant": vehicle}


def _both_loops(monkeypatch, runner, chunk=CHUNK):
    """``runner(chunk)`` with the C loop, then with the Python loop (blocks of ``chunk``
    rows)."""
    engaged = []
    original = wired_native.WiredRows.run

    def spy(self, *args):
        engaged.append(True)
        return original(self, *args)

    with monkeypatch.context() as m:
        m.setattr(wired_native.WiredRows, "run", spy)
        in_c = runner(chunk)
    assert engaged, "the C loop did not run"
    with monkeypatch.context() as m:
        m.setattr(wired_master, "wired_kernel", lambda: None)
        in_python = runner(chunk)
    return in_c, in_python


def _identical(a, b):
    assert (a.success, a.message, a.diverged, a.diverged_time) == \
           (b.success, b.message, b.diverged, b.diverged_time)
    np.testing.assert_array_equal(a.time, b.time)
    assert list(a.signals) == list(b.signals)
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=name)


#: Per corner: (law, delay [s], force interpolation).
VEHICLES = {
    "four-ft": dict.fromkeys(CORNERS, ("ft", 0.04, "linear")),
    "mixed": {"fl": ("ft", 0.04, "linear"), "fr": ("emod", 0.0405, "hold"),
              "rl": ("skyhook", 0.0335, "linear"), "rr": ("passive", 0.0, "linear")},
    "passive": dict.fromkeys(CORNERS, ("passive", 0.01, "linear")),
}


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_vehicle_in_c_gives_the_python_loops_rows(native, monkeypatch, vehicle):
    road = make_vehicle_road("iso8608-C", 20.0, wheelbase=2.8, track_front=1.6,
                             track_rear=1.6, step=STEP, duration=1.0, seed=3)
    corners = {c: Corner(make_controller(law, native, tau), tau, force_interpolation=how)
               for c, (law, tau, how) in VEHICLES[vehicle].items()}
    table = vehicle_table(native["VehicleRidePlant"], road, corners)
    experiment = Experiment(road=road, stop_time=1.0, step=STEP)
    a, b = _both_loops(monkeypatch, lambda rows: run_wired(table, experiment, block_rows=rows))
    assert a.success and len(a.time) == 1001, a.message
    assert np.any(a["actuator_force_fl"]) == (vehicle != "passive")
    _identical(a, b)


class _RoadJumpingAt(BumpRoad):
    """The bump, then 1e300 m from ``at`` seconds: the plant's state overflows in a step."""

    def __init__(self, at: float):
        super().__init__()
        self.at = at

    def height(self, t):
        t = np.asarray(t, dtype=float)
        return np.where(t < self.at - 1e-9, super().height(t), 1e300)


@pytest.mark.parametrize("stop", ["diverged", "failed"])
def test_a_run_that_stops_early_stops_both_loops_at_the_same_row(native, monkeypatch, stop):
    if stop == "diverged":
        experiment = Experiment(road=BumpRoad(), stop_time=2.0, delay=0.04,
                                divergence_limit=0.07)
    else:
        experiment = Experiment(road=_RoadJumpingAt(0.7), stop_time=1.0, delay=0.01,
                                divergence_limit=float("inf"))
    controller = make_controller("ft", native, experiment.delay)
    table = quarter_car_table(native["QuarterCarPlant"], experiment.road, experiment.delay,
                              controller)
    a, b = _both_loops(monkeypatch, lambda rows: run_wired(table, experiment, block_rows=rows),
                       chunk=64)
    if stop == "diverged":
        assert a.diverged and 2 * 64 < len(a.time) < 2001, a.message  # in the third block
    else:
        assert a.message.startswith("FMU 'plant' failed at t = 0.699 s: doStep returned "
                                    "Discard"), a.message
        assert not a.success and len(a.time) == 700
    _identical(a, b)


class _FlagRaisedAtLook:
    """An interrupt flag that reads raised from its ``n``-th look on (a Ctrl-C)."""

    def __init__(self, n: int):
        self.looks, self.n = 0, n

    @property
    def raised(self) -> bool:
        self.looks += 1
        return self.looks >= self.n

    def restore(self):
        pass


def test_ctrl_c_is_seen_within_interrupt_rows(native, monkeypatch):
    """The C loop looks at the flag every INTERRUPT_ROWS rows: a Ctrl-C at its third look
    ends the run there, its rows kept."""
    monkeypatch.setattr(wired_master, "_InterruptFlag", lambda: _FlagRaisedAtLook(3))
    experiment = Experiment(road=make_road("rough-lane"), stop_time=2.0, delay=0.04)
    table = quarter_car_table(native["QuarterCarPlant"], experiment.road, 0.04,
                              make_controller("ft", native, 0.04))
    result = run_wired(table, experiment)
    rows = 2 * wired_native.INTERRUPT_ROWS
    assert not result.success and len(result.time) == rows
    assert result.message == f"interrupted at t = {rows * STEP:.6g} s"


def test_the_switch_turns_the_wired_c_loop_off(monkeypatch):
    monkeypatch.setenv("COSIM_NATIVE_LOOP", "0")
    assert wired_native.wired_kernel() is None


def test_without_a_compiler_the_wired_master_runs_its_python_loop(native, monkeypatch,
                                                                    tmp_path):
    """No library built yet and no compiler: no C loop, and the run completes in Python."""
    monkeypatch.setattr(native_loop.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(native_loop, "find_compiler", lambda: None)
    native_loop._compiled.cache_clear()
    wired_native._function.cache_clear()
    try:
        assert wired_native.wired_kernel() is None
        monkeypatch.setattr(wired_native.WiredRows, "run", None)  # would fail if called
        experiment = Experiment(road=make_road("bump"), stop_time=0.2, delay=0.01)
        table = quarter_car_table(native["QuarterCarPlant"], experiment.road, 0.01,
                                  make_controller("ft", native, 0.01))
        result = run_wired(table, experiment)
        assert result.success and len(result.time) == 201, result.message
    finally:
        native_loop._compiled.cache_clear()
        wired_native._function.cache_clear()
