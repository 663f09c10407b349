"""Instances of the native FMUs on threads run as each alone (checklist item 34).

Random call sequences, legal or not, and the reset after them (items 8 and 38): the
state machine of tests/support/fmi_fuzzer.py, run by tests/native/test_fmi_fuzzer.py."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest
from support.native_fmi import NativeSlave

pytestmark = pytest.mark.integration

H = 1e-3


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


#: fmpy loads an FMU's library by changing the process's working directory there and
#: back (fmpy/fmi1.py, _FMU.__init__), which is not thread-safe: two threads loading at
#: once can leave the process in one FMU's folder, which its TemporaryDirectory then
#: deletes, and every later os.getcwd() fails (seen once in CI: 77 tests after this one
#: failed). So the instances are made one at a time; their steps run concurrently.
_LOADING = threading.Lock()


def test_instances_on_threads_equal_each_alone(native_fmus, reference):
    results = {}
    cwd = os.getcwd()

    def work(i):
        name = sorted(native_fmus)[i % 2]
        with _LOADING:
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
    assert len(results) == 4 and os.getcwd() == cwd
    for name, run in results.values():
        np.testing.assert_array_equal(run, reference[name])
