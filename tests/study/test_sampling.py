"""The sampling study's table (cosim/study/sampling.py): Richardson's limit and the
deviations, on metrics whose dependence on h is known exactly."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from cosim.engine.point import RunPoint
from cosim.study import sampling


def _outcomes(cases, value, diverged=()):
    return {sampling.key(case, h): SimpleNamespace(metrics={
        "diverged": case in diverged, **{name: value(case, name, h) for name in sampling.HEADLINE}})
        for case in cases for h in sampling.STEPS}


def test_every_case_runs_at_every_step():
    cases = {"bump/ft": RunPoint(road="bump"), "b/emod": RunPoint(road="rough-lane",
                                                                  controller="emod")}
    runs = sampling.runs(cases)
    assert [(r.key, r.point.step) for r in runs] == [
        (sampling.key(c, h), h) for c in cases for h in sampling.STEPS]
    assert runs[0].key == "sampling/bump/ft@2" and runs[-1].point.controller == "emod"


def test_a_second_order_error_is_extrapolated_exactly():
    """m(h) = m0 (1 + c h^2): the limit is m0 and the deviation c h^2 at every step."""
    m0 = {name: 1.0 + i for i, name in enumerate(sampling.HEADLINE)}
    c = 300.0  # 1/s^2: 0.12 % at 2 ms

    def value(case, name, h):
        return m0[name] * (1.0 + c * h * h)

    rows = sampling.table(_outcomes(["x"], value), ["x"])
    assert [r["metric"] for r in rows] == list(sampling.HEADLINE)
    for r in rows:
        assert r["limit"] == pytest.approx(m0[r["metric"]], rel=1e-12)
        for h in sampling.STEPS:
            assert r[f"deviation h={h * 1e3:g}ms"] == pytest.approx(c * h * h, rel=1e-9)
    lines = sampling.report_lines(rows)
    assert lines[0] == "## Sampling sensitivity (not in the paper)"
    assert "- at h = 1 ms every metric is within 0.03 % of its limit." in lines
    assert sum(line.startswith("| x |") for line in lines) == len(sampling.HEADLINE)


def test_a_diverged_case_has_no_limit():
    rows = sampling.table(_outcomes(["ok", "bad"], lambda case, name, h: 1.0 + h,
                                    diverged=("bad",)), ["ok", "bad"])
    bad = [r for r in rows if r["case"] == "bad"]
    assert all(r["limit"] is None and r["deviation h=1ms"] is None for r in bad)
    assert all("| – | – | – | – |" in line for line in sampling.report_lines(rows)
               if line.startswith("| bad |"))
