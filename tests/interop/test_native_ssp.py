"""``cosim export-ssp --fmus native``: the whole loop native, run by fmpy.ssp with no Python
FMU in it, against the project's master (issue 22, item 4, fmpy.ssp part).

The difference from the master is fmpy.ssp's start alone (tests/interop/test_ssp.py):
fmpy.ssp never reads the FMUs' initial outputs, so during the first step every connected
input is 0 -- the plant gets road slope 0 over [0, h) where the master gives it the
bump's. Started from rest on a road that is flat at t = 0 the two are equal to round-off.
"""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support.hosts import late_bump, master, rel_error

from cosim.cli.main import main
from cosim.engine.experiment import Experiment
from cosim.interop.host_support import needs_execution_tool
from cosim.interop.ssp import loop_spec
from cosim.interop.ssp_hosts import run_fmpy_ssp
from cosim.roads import BumpRoad

pytestmark = pytest.mark.integration

STOP, STEP, DELAY = 0.5, 1e-3, 0.04
COMPARED = ("plant.body_displacement", "plant.body_acceleration", "plant.suspension_stroke",
            "controller.actuator_force")
#: Measured relative differences (of each signal's peak) from the master, 0.5 s of the bump
#: from t = 0: all from the zero first step.
MEASURED = {"plant.body_displacement": 7.2e-6, "plant.body_acceleration": 5.0e-5,
            "plant.suspension_stroke": 9.2e-6}


def _packed(ssp: Path) -> dict[str, bool]:
    """``{FMU file: needsExecutionTool}`` of every FMU the SSP holds."""
    with tempfile.TemporaryDirectory() as tmp:
        zipfile.ZipFile(ssp).extractall(tmp)
        return {p.name: needs_execution_tool(p) for p in Path(tmp, "resources").glob("*.fmu")}


def _column(result, name: str) -> np.ndarray:
    """The master's signal of an SSP column, at fmpy.ssp's rows (t_1 ... t_n)."""
    return result.signals[name.split(".", 1)[1]][1:]


@pytest.fixture(scope="module")
def native_ssp(tmp_path_factory, native_fmus):
    out = tmp_path_factory.mktemp("native_ssp") / "loop.ssp"
    assert main(["export-ssp", "--fmus", "native", "--out", str(out), "--stop-time", str(STOP),
                 "--plant-set", "x1_0=0.0"]) == 0
    return out


def test_every_packed_fmu_is_native(native_ssp):
    packed = _packed(native_ssp)
    assert packed == {f"{name}.fmu": False for name in
                      ("QuarterCarPlant", "SuspensionController", "InputDelay", "RoadPlayer")}


def test_fmpy_ssp_runs_it_and_differs_from_the_master_by_its_start(native_ssp, native_fmus):
    result = run_fmpy_ssp(native_ssp, STOP, STEP)
    exp = Experiment(road=BumpRoad(), stop_time=STOP, step=STEP, delay=DELAY)
    reference = master(native_fmus, exp, {"x1_0": 0.0})
    errors = {n: rel_error(result[n], _column(reference, n)) for n in COMPARED}
    for name, measured in MEASURED.items():
        assert measured / 2 < errors[name] < measured * 2, (name, errors[name])
    assert errors["controller.actuator_force"] < 1e-3, errors
    assert np.abs(result["plant.body_displacement"]).max() > 1e-3


def test_from_rest_on_a_late_bump_it_equals_the_master(native_fmus, tmp_path):
    from cosim.interop.ssp import export_ssp

    exp = Experiment(road=late_bump(0.1), stop_time=STOP, step=STEP, delay=DELAY)
    path = export_ssp(tmp_path / "rest.ssp", loop_spec(exp, {"law": "ft"}, {"x1_0": 0.0}),
                      native_fmus)
    assert not any(_packed(path).values())
    result = run_fmpy_ssp(path, STOP, STEP)
    reference = master(native_fmus, exp, {"x1_0": 0.0})
    for name in COMPARED:
        assert rel_error(result[name], _column(reference, name)) < 1e-12, name
