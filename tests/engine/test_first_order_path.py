"""The first-order scheme stays selectable and bitwise what it was: ``integrator = "euler"``
with the force held over each step (``force_interpolation = "hold"``, so the plant's
``actuator_force_rate`` stays 0 and the master gives the controller
``coupling_delay_steps = 1``) reproduces, column by column and bit for bit, the results the
code had before the second-order scheme existed. The fingerprints were recorded from that
code (commit cb9ea14, with the current ISO 8608 road synthesis) by the command in
``tests/support/first_order_record.py``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.first_order_record import NEW_SETTINGS, RUNS, platform_tag, record
from support.paths import SUPPORT

from cosim.engine.point import RunPoint, run_point

pytestmark = pytest.mark.integration

RECORDED = json.loads((SUPPORT.parent / "engine" / "data" / "first_order.json").read_text())

# Bit patterns are comparable only on the platform they were recorded on (another numpy or
# BLAS may round differently); elsewhere, regenerate them (tests/support/first_order_record.py).
pytestmark = [pytestmark, pytest.mark.skipif(
    RECORDED["platform"] != platform_tag(),
    reason=f"fingerprints recorded on {RECORDED['platform']}, this is {platform_tag()}")]


@pytest.fixture(scope="module")
def first_order_runs(fmus):
    return record({k: str(v) for k, v in fmus.items()}, NEW_SETTINGS["controller"],
                  NEW_SETTINGS["run"])


@pytest.mark.parametrize("name", list(RUNS))
def test_euler_with_a_held_force_gives_bitwise_the_recorded_results(first_order_runs, name):
    recorded, now = RECORDED["runs"][name], first_order_runs[name]
    assert now["last"] == recorded["last"]  # the readable part first
    assert set(now["master"]) - set(recorded["master"]) == {"actuator_force_delayed_rate"}
    for column, digest in recorded["master"].items():
        assert now["master"][column] == digest, f"{name}: master column {column} differs"
    assert now.get("plain") == recorded.get("plain"), f"{name}: the plain loop differs"


def test_the_held_force_has_no_rate_and_the_default_scheme_differs(fmus):
    """The fingerprints can tell the schemes apart: the default (ab2, the force as a line)
    gives other results, and the held force's rate column is zero throughout."""
    settings = dict(RUNS["bump-ft-40ms"][0])
    held = run_point(RunPoint(**settings, parameters=(("integrator", "euler"),)), fmus,
                     force_interpolation="hold")
    assert not held["actuator_force_delayed_rate"].any()
    default = record({k: str(v) for k, v in fmus.items()}, names=["bump-ft-40ms"])[
        "bump-ft-40ms"]
    recorded = RECORDED["runs"]["bump-ft-40ms"]
    assert default["master"]["body_displacement"] != recorded["master"]["body_displacement"]
    assert np.isfinite(default["last"]["body_displacement"])
