"""The reusable Dask runner: one cluster, the FMUs sent once, many batches in run order."""

from __future__ import annotations

import math

import pytest

from cosim.engine.point import POINT_FMUS, RunPoint
from cosim.errors import CosimError
from cosim.sweep.cluster import DaskRunner
from cosim.sweep.execute import execute_run
from cosim.sweep.spec import SweepRun

pytestmark = pytest.mark.integration


def _run(index: int, **settings) -> SweepRun:
    point = RunPoint(road="iso8608-C", speed=20.0, seed=0, stop_time=0.2, **settings)
    return SweepRun(index, point)


def _same(a: dict, b: dict) -> bool:
    """Equal dicts, NaN equal to NaN."""
    def key(d):
        return {k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in d.items()}
    return key(a) == key(b)


def test_many_batches_on_one_cluster_come_back_in_run_order(fmus):
    with DaskRunner(fmus, POINT_FMUS, workers=2) as runner:
        assert runner.n_workers == 2
        first, interrupted, run_s = runner.map(execute_run, [
            _run(0, controller="ft"), _run(1, controller="passive"),
            _run(2, controller="ft", parameters=(("k_s", 1e200),))])
        # The same indices again: a new batch, not the cached results of the first.
        second, _, _ = runner.map(execute_run, [_run(0, controller="skyhook"),
                                                _run(1, controller="ft", delay=0.02)])
    assert not interrupted and run_s > 0
    assert [r["error"] == "" for r in first] == [True, True, False]
    assert "non-finite value" in first[2]["error"]
    assert first[1]["metrics"]["actuator_force_peak"] == 0.0  # passive
    assert first[0]["metrics"]["actuator_force_peak"] > 0.0
    alone = execute_run(_run(0, controller="skyhook"), fmus)
    assert _same(second[0]["metrics"], alone["metrics"])  # the skyhook run, bit for bit
    assert second[1]["metrics"] != first[0]["metrics"]
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in first + second)


def test_map_needs_the_runner_entered(fmus):
    runner = DaskRunner(fmus, POINT_FMUS, workers=1)
    with pytest.raises(CosimError, match="needs the runner entered"):
        runner.map(execute_run, [_run(0)])
