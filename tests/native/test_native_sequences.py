"""Any sequence of FMI calls, legal or not, with any values, ends in statuses the layer may
return (fmi2OK, fmi2Discard, fmi2Error; never fmi2Fatal) and never in a crash; and a reset
after it gives bitwise a fresh instance's run (checklist items 8, 34 and 38)."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.native_fmi import NativeSlave

pytestmark = pytest.mark.integration

ALLOWED = {0, 2, 3}
H = 1e-3
_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -1.0, 1e-3, 1e300]))
_OPERATIONS = st.lists(st.one_of(
    st.tuples(st.just("setupExperiment"), st.sampled_from([0.0, 1.0])),
    st.tuples(st.just("enterInitializationMode")),
    st.tuples(st.just("exitInitializationMode")),
    st.tuples(st.just("doStep"), st.sampled_from([None, 0.0, 0.5]),
              st.sampled_from([H, 2 * H, 0.0, -H, math.nan, math.inf])),
    st.tuples(st.just("setReal"), st.integers(0, 120), _VALUES),
    st.tuples(st.just("getReal"), st.integers(0, 120)),
    st.tuples(st.just("setString"), st.integers(0, 30), st.text(max_size=20)),
    st.tuples(st.just("terminate")),
    st.tuples(st.just("reset")),
    st.tuples(st.just("state")),
    st.tuples(st.just("deSerializeFMUstate"), st.binary(max_size=64)),
), max_size=25)


def _apply(slave, op, state_box) -> int:
    name, *args = op
    if name == "doStep":
        t = state_box["t"] if args[0] is None else args[0]
        status = slave.status("doStep", t, args[1])
        if status == 0:
            state_box["t"] = t + args[1]
        return status
    if name in ("setReal", "setString"):
        return slave.status(name, [args[0]], [args[1]])
    if name == "getReal":
        return slave.status(name, [args[0]])
    if name == "setupExperiment":
        state_box["t"] = args[0]
        return slave.status(name, None, args[0])
    if name == "reset":
        state_box["t"] = 0.0
    if name == "state":
        status, state = slave.call("getFMUstate")
        if status == 0:
            status = slave.status("setFMUstate", state)
            slave.status("freeFMUstate", state)
        return status
    return slave.status(name, *args)


def _fresh_run(slave, steps=30) -> np.ndarray:
    assert slave.start() == 0, slave.errors()
    outs = [v.valueReference for v in slave.md.modelVariables if v.causality == "output"]
    rows = []
    for k in range(steps):
        slave.fmu.doStep(k * H, H)
        rows.append(slave.fmu.getReal(outs))
    return np.array(rows)


@pytest.fixture(scope="module")
def reference(native_fmus):
    runs = {}
    for name, path in native_fmus.items():
        slave = NativeSlave(path, "fresh")
        runs[name] = _fresh_run(slave)
        slave.free()
    return runs


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ops=_OPERATIONS, name=st.sampled_from(["QuarterCarPlant", "SuspensionController"]))
def test_random_call_sequences_end_in_allowed_statuses(native_fmus, reference, ops, name):
    slave = NativeSlave(native_fmus[name], "fuzz")
    try:
        box = {"t": 0.0}
        for op in ops:
            assert _apply(slave, op, box) in ALLOWED, op
        assert slave.status("reset") == 0
        np.testing.assert_array_equal(_fresh_run(slave), reference[name])
    finally:
        slave.free()


def test_instances_on_threads_equal_each_alone(native_fmus, reference):
    results = {}

    def work(i):
        name = sorted(native_fmus)[i % 2]
        slave = NativeSlave(native_fmus[name], f"thread{i}")
        try:
            results[i] = (name, _fresh_run(slave, 30))
        finally:
            slave.free()

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 4
    for name, run in results.values():
        np.testing.assert_array_equal(run, reference[name])
