"""The quarter car's runs (run_point, master.run: run_wired's N = 1 case) in the master's C
loop (cosim.engine.wired_native over cosim.engine.native_loop) give the rows of its Python
loop (cosim.engine.wired_python), bit for bit, with the native FMUs: over several blocks,
at every kind of delay and force interpolation, and where a run stops early (divergence,
the end of a finite road, a failed call)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine import native_loop, wired_master, wired_native
from cosim.engine.controllers import make_controller
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.engine.point import RunPoint, run_point
from cosim.roads import BumpRoad

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def both(fmus, native_fmus):
    if wired_native.wired_kernel() is None:
        pytest.skip("the C loop could not be built here")
    return {**fmus, **native_fmus}


def _both_loops(monkeypatch, runner):
    """``runner()`` with the C loop, then with the Python loop."""
    engaged = []
    original = wired_native.WiredRows.run

    def spy(self, *args):
        engaged.append(True)
        return original(self, *args)

    with monkeypatch.context() as m:
        m.setattr(wired_native.WiredRows, "run", spy)
        in_c = runner()
    assert engaged, "the C loop did not run"
    with monkeypatch.context() as m:
        m.setattr(wired_master, "wired_kernel", lambda: None)
        in_python = runner()
    return in_c, in_python


def _identical(a, b):
    assert (a.success, a.message, a.diverged, a.diverged_time) == \
           (b.success, b.message, b.diverged, b.diverged_time)
    np.testing.assert_array_equal(a.time, b.time)
    assert list(a.signals) == list(b.signals)
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=name)


@pytest.mark.parametrize("delay", [0.0, 0.0004, 0.01, 0.0405])
@pytest.mark.parametrize("interpolation", ["linear", "hold"])
def test_the_c_loop_gives_the_python_loops_rows(both, monkeypatch, delay, interpolation):
    point = RunPoint(road="rough-lane", delay=delay, stop_time=0.8)
    a, b = _both_loops(monkeypatch, lambda: run_point(
        point, both, force_interpolation=interpolation, block_rows=300))
    assert a.success and len(a.time) == 801
    _identical(a, b)


def test_a_divergence_in_a_later_block_stops_both_loops_at_the_same_row(both, monkeypatch):
    experiment = Experiment(road=BumpRoad(), stop_time=2.0, delay=0.04, divergence_limit=0.07)
    controller = make_controller("ft", both, 0.04, {})
    a, b = _both_loops(monkeypatch, lambda: run(both["QuarterCarPlant"], experiment,
                                                 controller=controller, block_rows=64))
    assert a.diverged and 64 < len(a.time) < 2001  # in the third block
    _identical(a, b)


class _RoadEndingAt(BumpRoad):
    """The bump, with no height after ``end`` seconds."""

    def __init__(self, end: float):
        super().__init__()
        self.end = end

    def height(self, t):
        t = np.asarray(t, dtype=float)
        return np.where(t <= self.end + 1e-9, super().height(t), np.nan)


def test_a_road_that_ends_stops_both_loops_at_the_same_row(both, monkeypatch):
    experiment = Experiment(road=_RoadEndingAt(0.7), stop_time=1.0, delay=0.01)
    controller = make_controller("ft", both, 0.01, {})
    a, b = _both_loops(monkeypatch, lambda: run(both["QuarterCarPlant"], experiment,
                                                 controller=controller, block_rows=256))
    assert not a.success and "non-finite height" in a.message
    assert a.time[-1] == pytest.approx(0.7)
    _identical(a, b)


def test_the_switch_turns_the_c_loop_off(monkeypatch):
    assert native_loop.library() is not None or wired_native.wired_kernel() is None
    monkeypatch.setenv(native_loop.SWITCH, "0")
    assert native_loop.library() is None and wired_native.wired_kernel() is None


def test_a_long_run_over_several_blocks_is_the_same_in_c(both, monkeypatch):
    point = RunPoint(road="iso8608-C", delay=0.04, stop_time=10.0)
    a, b = _both_loops(monkeypatch, lambda: run_point(point, both))
    assert len(a.time) == 10001 > wired_master.BLOCK_ROWS
    _identical(a, b)


class _RoadJumpingAt(BumpRoad):
    """The bump, then 1e300 m from ``at`` seconds: the plant's state overflows in a step."""

    def __init__(self, at: float):
        super().__init__()
        self.at = at

    def height(self, t):
        t = np.asarray(t, dtype=float)
        return np.where(t < self.at - 1e-9, super().height(t), 1e300)


def test_a_failed_fmu_call_ends_both_loops_with_the_same_error(both, monkeypatch):
    experiment = Experiment(road=_RoadJumpingAt(0.3), stop_time=1.0, delay=0.01,
                            divergence_limit=float("inf"))
    controller = make_controller("ft", both, 0.01, {})
    a, b = _both_loops(monkeypatch, lambda: run(both["QuarterCarPlant"], experiment,
                                                 controller=controller, block_rows=128))
    assert a.message.startswith("FMU 'plant' failed at t = 0.299 s: doStep returned Discard")
    assert not a.success and len(a.time) == 300  # in the third block
    _identical(a, b)
