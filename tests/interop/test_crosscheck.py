"""``cosim crosscheck``: FMI cross-check artefacts that fmpy's own cross-check tools accept,
and that fmpy's simulate_fmu reproduces (fmpy.cross_check.validate_result).

Both flavours (``flavour``): with the native plant and controller the artefacts hold the
native FMUs, the references are still the Python cores', and fmpy reproduces them to the
same 1e-12 of each signal's peak. Measured: 2.9e-15 (plant) and 4.1e-15 (controller) of the
peak with either flavour, the rounding of the %.16g reference files."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import read_csv, validate_test_fmu
from fmpy.util import read_ref_opt_file

from cosim.build.native import NATIVE_MODELS
from cosim.interop import crosscheck
from cosim.interop.host_support import needs_execution_tool

pytestmark = [pytest.mark.integration,
              # fmpy.cross_check imports scipy.ndimage.filters (deprecated in scipy)
              pytest.mark.filterwarnings("ignore::DeprecationWarning")]


@pytest.fixture(scope="module")
def artefacts(flavour_fmus, tmp_path_factory):
    return crosscheck.write_crosscheck(tmp_path_factory.mktemp("xc"), flavour_fmus)


def test_files_follow_the_cross_check_rules(flavour, artefacts, tmp_path):
    assert set(artefacts) == {"QuarterCarPlant", "SuspensionController", "RoadPlayer",
                              "InputDelay", "BaselineController"}
    native = {m for m, d in artefacts.items() if not needs_execution_tool(d / f"{m}.fmu")}
    assert native == (set(NATIVE_MODELS) if flavour == "native" else set())
    for model, folder in artefacts.items():
        # fmpy's vendor-repository validator reads FMI version/type/platform from the path
        vendor = tmp_path / "fmus" / "2.0" / "cs" / "linux64" / "ft-suspension-cosim" / "0.1.0"
        shutil.copytree(folder, vendor / model)
        assert validate_test_fmu(str(vendor / model)) == [], model
        opts = read_ref_opt_file(str(folder / f"{model}_ref.opt"))
        assert (opts["StartTime"], opts["StopTime"], opts["StepSize"]) == (
            0.0, crosscheck.STOP_TIME, crosscheck.STEP)
        for csv in folder.glob("*.csv"):
            assert csv.stat().st_size < crosscheck.MAX_CSV_BYTES, csv.name
            assert csv.read_text().splitlines()[0].startswith('"time",')
        ref = read_csv(str(folder / f"{model}_ref.csv"))
        assert len(ref.dtype.names) - 1 <= 10
        assert ref["time"][0] == opts["StartTime"] and ref["time"][-1] == opts["StopTime"]
    assert not (artefacts["RoadPlayer"] / "RoadPlayer_in.csv").exists()  # no inputs


def test_fmpy_reproduces_every_reference(artefacts):
    for model, folder in artefacts.items():
        opts = read_ref_opt_file(str(folder / f"{model}_ref.opt"))
        ref = read_csv(str(folder / f"{model}_ref.csv"))
        inputs = folder / f"{model}_in.csv"
        result = simulate_fmu(str(folder / f"{model}.fmu"), stop_time=opts["StopTime"],
                              output_interval=opts["StepSize"],
                              input=read_csv(str(inputs)) if inputs.exists() else None,
                              output=list(ref.dtype.names[1:]))
        assert validate_result(result, ref, opts["StartTime"], opts["StopTime"]) is None, model
        for name in ref.dtype.names[1:]:
            scale = max(np.abs(ref[name]).max(), 1e-300)
            assert np.abs(result[name] - ref[name]).max() / scale < 1e-12, f"{model}.{name}"
