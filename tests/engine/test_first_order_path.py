"""The first-order scheme stays selectable and what it was: ``integrator = "euler"`` with the
force held over each step (``force_interpolation = "hold"``, so the plant's
``actuator_force_rate`` stays 0 and the master gives the controller
``coupling_delay_steps = 1``) reproduces the results the code had before the second-order
scheme existed, column by column, against the readable references in
``tests/engine/data/first_order/`` (how they were made and how to regenerate them:
``tests/support/first_order_record.py``).

Tolerance. The references were computed on another processor than the one that checks them,
and numpy's SIMD reductions and OpenBLAS's kernels round differently on different processors.
Measured here: with numpy's AVX2 kernels disabled and OpenBLAS on its oldest kernels
(``NPY_DISABLE_CPU_FEATURES=X86_V3 OPENBLAS_CORETYPE=Prescott``), every physical signal and
the force came out bitwise equal, and the norms W_norm and O_norm differed by at most 8e-16 of
their peaks; the last values of the digests recorded on the references' own CPU agreed with
this machine's to 1.5e-15 of the peak. A change of the scheme moves the signals by 1e-3 of
their peaks or more (the last test). :data:`RTOL_PEAK` = 1e-12 of each column's peak sits
between the two, 1000 times above the round-off.

lambda_min(H) is itself round-off with the paper's FLS (the smallest eigenvalue of a
rank-deficient H, about eps * ||H|| = 1e-18; it changed by half of itself between the two
kernels): it gets the absolute tolerance :data:`LAMBDA_ATOL` on top, far below the 5e-6 it
reaches in the run whose FLS is excited (``rough-ft-pe-setup``).
"""

from __future__ import annotations

import numpy as np
import pytest
from support.first_order_record import (
    EVERY,
    NEW_SETTINGS,
    RUNS,
    read_csv,
    record,
    recorded_columns,
    sample_rows,
)
from support.paths import SUPPORT

from cosim.engine.point import RunPoint, run_point

pytestmark = pytest.mark.integration

REFERENCES = SUPPORT.parent / "engine" / "data" / "first_order"
#: Allowed difference, as a share of the column's peak in the reference (module docstring).
RTOL_PEAK = 1e-12
#: Allowed absolute difference of lambda_min_H on top (module docstring).
LAMBDA_ATOL = 1e-15


def assert_close_to_reference(now: dict, reference: dict, label: str) -> None:
    assert list(now) == list(reference), f"{label}: columns differ"
    rows = sample_rows(len(now["time"]))
    for column, expected in reference.items():
        actual = np.asarray(now[column], dtype=float)[rows]
        finite = np.isfinite(expected)
        assert np.array_equal(finite, np.isfinite(actual)), f"{label}: {column}: NaN moved"
        peak = np.max(np.abs(expected[finite]), initial=0.0)
        atol = RTOL_PEAK * peak + (LAMBDA_ATOL if column == "lambda_min_H" else 0.0)
        np.testing.assert_allclose(actual[finite], expected[finite], rtol=0, atol=atol,
                                   err_msg=f"{label}: column {column} (peak {peak:.3g})")


@pytest.fixture(scope="module")
def first_order_runs(fmus):
    return record({k: str(v) for k, v in fmus.items()}, NEW_SETTINGS["controller"],
                  NEW_SETTINGS["run"])


@pytest.mark.parametrize("name", list(RUNS))
def test_euler_with_a_held_force_gives_the_recorded_results(first_order_runs, name):
    now = first_order_runs[name]
    assert_close_to_reference(now["master"], read_csv(REFERENCES / f"{name}.csv"), name)
    plain = REFERENCES / f"{name}.plain.csv"
    assert ("plain" in now) == plain.exists()
    if plain.exists():
        assert_close_to_reference(now["plain"], read_csv(plain), f"{name} (plain loop)")


def test_every_run_has_its_reference_and_no_reference_is_stale():
    names = {p.name.removesuffix(".csv").removesuffix(".plain")
             for p in REFERENCES.glob("*.csv")}
    assert names == set(RUNS)


def test_the_reference_check_sees_a_change_of_1e_9_of_the_peak():
    """The comparison is not vacuous: a column off by 1e-9 of its peak fails it."""
    reference = read_csv(REFERENCES / "bump-ft-40ms.csv")
    n = (len(reference["time"]) - 1) * EVERY + 1
    full = {c: np.zeros(n) for c in reference}
    rows = sample_rows(n)
    for c, values in reference.items():
        full[c][rows] = values
    assert_close_to_reference(full, reference, "itself")
    full["body_displacement"][rows[-1]] += 1e-9 * np.max(np.abs(reference["body_displacement"]))
    with pytest.raises(AssertionError, match="body_displacement"):
        assert_close_to_reference(full, reference, "shifted")


def test_the_held_force_has_no_rate_and_the_default_scheme_differs(fmus):
    """The references tell the schemes apart: the default (ab2, the force as a line) is far
    outside the tolerance, and the held force's rate column is zero throughout."""
    settings = dict(RUNS["bump-ft-40ms"][0])
    held = run_point(RunPoint(**settings, parameters=(("integrator", "euler"),)), fmus,
                     force_interpolation="hold")
    assert not held["actuator_force_delayed_rate"].any()
    default = record({k: str(v) for k, v in fmus.items()}, names=["bump-ft-40ms"])[
        "bump-ft-40ms"]["master"]
    reference = read_csv(REFERENCES / "bump-ft-40ms.csv")
    rows = sample_rows(len(default["time"]))
    x1, x1_ref = default["body_displacement"][rows], reference["body_displacement"]
    assert np.max(np.abs(x1 - x1_ref)) > 1e-3 * np.max(np.abs(x1_ref))
    assert recorded_columns(default) == list(reference)
