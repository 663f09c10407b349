"""The master runs the FMI 3.0 variants of the native FMUs (issue 22, item 3): ``--fmi 3`` on
every command that takes ``--fmus``, what it refuses, and ``cosim run --fmus native --fmi 3``
against ``--fmi 2``.

Tolerance: none, the results are compared bitwise. Both versions are the same C core and
the same shared FMI layer built by the same compiler on this machine; the FMI 3.0 wrapper
only translates value references and types (``fmu_common/native/fmi3_cs.c``), and the
master does the same arithmetic around either (the C loop calls both versions' functions
from the same code; the Python loop adds a call, no arithmetic). A difference of one bit
would be a defect of the wrapper or of the master, not round-off.
"""

from __future__ import annotations

import ctypes
import json
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

from cosim.cli import common
from cosim.cli.main import main
from cosim.engine import wired_master, wired_native
from cosim.engine.fmi3_slave import TERMINATED, RawStep3, references, scalar_variables
from cosim.engine.fmu_instance import FMUInstance
from cosim.engine.point import RunPoint, run_point
from cosim.engine.results import read_csv
from cosim.errors import ConfigurationError, FMUStepError

pytestmark = pytest.mark.integration

PLANT, CONTROLLER = "QuarterCarPlant", "SuspensionController"
#: The commands with --fmus; export-ssp refuses --fmi 3.
COMMANDS = ("run", "sweep", "tune", "comfort", "reproduce", "frequency-response", "export-ssp")
SENSORS = ["body_displacement", "body_velocity", "body_acceleration"]
W_HAT = [f"W_hat[{i}]" for i in range(1, 65)]


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory, fmus, native_fmus, native3_fmus):
    """A folder as ``cosim build --fmus both`` and ``cosim build --fmus native --fmi 3``
    write it: the Python FMUs, DIR/native and DIR/native-fmi3."""
    folder = tmp_path_factory.mktemp("fmi23")
    for sub, built in (("", fmus), ("native", native_fmus), ("native-fmi3", native3_fmus)):
        (folder / sub).mkdir(exist_ok=True)
        for name, path in built.items():
            shutil.copy(path, folder / sub / f"{name}.fmu")
    return folder


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_with_fmus_takes_fmi_2_or_3(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert "--fmi {2,3}" in capsys.readouterr().out


@pytest.mark.parametrize("flavour", [[], ["--fmus", "python"]])
def test_fmi_3_without_fmus_native_is_one_line_of_refusal(flavour, tmp_path, capsys):
    assert main(["run", "--fmi", "3", *flavour, "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--fmi 3 needs --fmus native" in err, err
    assert not (tmp_path / "o").exists()
    with pytest.raises(ConfigurationError, match="--fmi 3 needs --fmus native"):
        common.fmu_paths(None, tmp_path, (PLANT,), "python", "3")


def test_export_ssp_refuses_fmi_3(tmp_path, capsys):
    assert main(["export-ssp", "--fmus", "native", "--fmi", "3",
                 "--out", str(tmp_path / "loop.ssp")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "FMI 2.0 FMUs only" in err, err
    assert not (tmp_path / "loop.ssp").exists()


def test_fmi_3_takes_native_fmi3_and_says_how_to_build_what_is_missing(fmu_dir, tmp_path):
    names = (PLANT, CONTROLLER, "InputDelay", "RoadPlayer", "BaselineController")
    paths = common.fmu_paths(fmu_dir, tmp_path, names, "native", "3")
    assert paths == {n: fmu_dir / "native-fmi3" / f"{n}.fmu" for n in names}
    with pytest.raises(ConfigurationError, match=r"native-fmi3/QuarterCarPlant\.fmu; run "
                       r"'cosim build --fmus native --fmi 3 --out "):
        common.fmu_paths(tmp_path, tmp_path, (PLANT,), "native", "3")


def _run(fmu_dir, out, fmi: str, *options) -> dict:
    assert main(["run", "--fmus", "native", "--fmi", fmi, "--fmu-dir", str(fmu_dir),
                 "--out", str(out), "--no-plot", "-q", "--road", "bumpy-random",
                 "--delay", "0.04", "--stop-time", "3", *options]) == 0
    return read_csv(out / "result.csv")


@pytest.mark.parametrize("law", ["ft", "sigma"])
def test_cosim_run_fmi_3_equals_fmi_2_bitwise(fmu_dir, tmp_path, law):
    """ft is the paper's law with delay compensation; every controller output recorded."""
    runs = {fmi: _run(fmu_dir, tmp_path / fmi, fmi, "--controller", law, "--record-weights")
            for fmi in ("2", "3")}
    two, three = runs["2"], runs["3"]
    assert list(three) == list(two) and set(W_HAT) <= set(three)
    assert three["time"][-1] == 3.0
    for name, x in two.items():
        np.testing.assert_array_equal(three[name], x, err_msg=name)
    moved = {n: np.nanmax(two[n]) - np.nanmin(two[n]) for n in ("W_hat[17]", "actuator_force")}
    assert moved["W_hat[17]"] > 0 and moved["actuator_force"] > 100.0, moved
    for fmi in ("2", "3"):
        record = json.loads((tmp_path / fmi / "metrics.json").read_text())["provenance"]
        assert {record["fmus"][n]["fmi_version"] for n in (PLANT, CONTROLLER)} == {f"{fmi}.0"}


def test_a_baseline_runs_its_fmi3_variant_with_the_results_of_fmi2(fmu_dir, tmp_path):
    """The native BaselineController has an FMI 3.0 variant too: with --fmi 3 the plant and
    the baseline are both FMI 3.0, with the results of their FMI 2.0 builds, bit for bit."""
    two, three = (_run(fmu_dir, tmp_path / fmi, fmi, "--controller", "skyhook")
                  for fmi in ("2", "3"))
    for name, x in two.items():
        np.testing.assert_array_equal(three[name], x, err_msg=name)
    fmus = json.loads((tmp_path / "3" / "metrics.json").read_text())["provenance"]["fmus"]
    assert (fmus[PLANT]["fmi_version"], fmus["BaselineController"]["fmi_version"]) == (
        "3.0", "3.0")


def test_the_python_loop_runs_fmi3_with_the_c_loops_rows(native3_fmus, monkeypatch):
    """run_point's master (run_wired) with the FMI 3.0 FMUs: its C loop and its Python
    loop give the same rows."""
    if wired_native.wired_kernel() is None:
        pytest.skip("the C loop could not be built here")
    point = RunPoint(road="rough-lane", controller="ft", delay=0.0405, stop_time=0.6)
    engaged, original = [], wired_native.WiredRows.run
    with monkeypatch.context() as m:
        m.setattr(wired_native.WiredRows, "run",
                  lambda self, *args: engaged.append(1) or original(self, *args))
        in_c = run_point(point, native3_fmus, block_rows=250)
    assert engaged, "the C loop did not run"
    monkeypatch.setattr(wired_master, "wired_kernel", lambda: None)
    in_python = run_point(point, native3_fmus, block_rows=250)
    assert in_c.success and in_python.success and len(in_c.time) == 601
    for name, x in in_c.signals.items():
        np.testing.assert_array_equal(in_python.signals[name], x, err_msg=name)


def _w_hat_after_steps(path, names) -> dict[str, np.ndarray]:
    """Run the controller alone 40 steps on made-up sensor values; its outputs ``names``."""
    with FMUInstance(path, "c") as ctrl:
        ctrl.initialize(0.0, 1.0, {})
        port = ctrl.real_port(SENSORS, names, 1e-3)
        for k in range(40):
            port.set([0.01 * np.sin(0.3 * k), 0.1 * np.cos(0.2 * k), -1.0 + 0.05 * k])
            port.step(k * 1e-3, 1e-3)
        values = port.get()
        whole = ctrl.get_real(ctrl.value_references(W_HAT))
    return {"port": np.array(values), "get_real": whole}


def test_w_hat_read_as_an_array_equals_the_fmi2_scalars(native_fmus, native3_fmus):
    names = ["actuator_force", *W_HAT, "W_norm"]
    two = _w_hat_after_steps(native_fmus[CONTROLLER], names)
    three = _w_hat_after_steps(native3_fmus[CONTROLLER], names)
    np.testing.assert_array_equal(three["port"], two["port"])
    np.testing.assert_array_equal(three["get_real"], two["port"][1:65])
    assert len(set(three["get_real"])) > 32  # 64 weights, not one value repeated
    # W_norm is |W_hat| (to the rounding of a sum of 64 squares in another order)
    w_hat = three["get_real"]
    assert three["port"][-1] == pytest.approx(np.sqrt(np.dot(w_hat, w_hat)), rel=1e-15)


def test_part_of_an_fmi3_array_is_refused_with_its_whole_range(native3_fmus):
    with FMUInstance(native3_fmus[CONTROLLER], "c") as ctrl:
        assert ctrl.fmi_version == 3 and ctrl.variable("W_hat[64]").index == 63
        with pytest.raises(ConfigurationError, match=r"W_hat is an FMI 3\.0 array of 64 "
                           r"values.*W_hat\[1\] \.\. W_hat\[64\].*got W_hat\[3\]"):
            ctrl.value_references(["W_norm", "W_hat[3]"])
        with pytest.raises(ConfigurationError, match="array of 64"):
            ctrl.value_references(list(reversed(W_HAT)))
    result = None
    with pytest.raises(ConfigurationError, match=r"got W_hat\[1\], W_hat\[2\]"):
        result = run_point(RunPoint(stop_time=0.01), native3_fmus,
                           controller_outputs=["W_hat[1]", "W_hat[2]"])
    assert result is None


def test_an_fmu_that_asks_to_terminate_ends_the_step_with_a_failure(native3_fmus):
    prototype = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double,
                                 ctypes.c_double, ctypes.c_bool,
                                 *[ctypes.POINTER(ctypes.c_bool)] * 3,
                                 ctypes.POINTER(ctypes.c_double))

    def do_step(instance, t, h, no_set, event, terminate, early, last):
        terminate[0] = t >= 0.002
        last[0] = t + h
        return 0

    step = RawStep3(prototype(do_step))
    assert [step(None, t, 1e-3, None) for t in (0.0, 0.001, 0.002)] == [0, 0, TERMINATED]
    with FMUInstance(native3_fmus[PLANT], "plant") as plant:
        plant.initialize(0.0, 1.0, {})
        port = plant.real_port(["actuator_force"], ["body_displacement"])
        with pytest.raises(FMUStepError, match="doStep returned terminateSimulation"):
            port.check("doStep", TERMINATED, 0.002)
        port.step(0.0, 1e-3)  # not Fatal: the instance is still usable


def _md(*variables):
    return SimpleNamespace(modelVariables=[SimpleNamespace(
        name=name, type=kind, causality="output", variability="continuous", unit=None,
        description=None, valueReference=vr, dimensions=[SimpleNamespace(start=d) for d in dims])
        for name, kind, vr, dims in variables])


def test_arrays_of_several_dimensions_are_named_row_major_and_structural_ones_refused():
    scalars = scalar_variables(_md(("A", "Float64", 5, [2, 3]), ("n", "Int32", 6, [])))
    assert list(scalars) == ["A[1,1]", "A[1,2]", "A[1,3]", "A[2,1]", "A[2,2]", "A[2,3]", "n"]
    assert (scalars["A[2,1]"].index, scalars["A[2,1]"].size, scalars["n"].type) == (
        3, 6, "Integer")
    assert references(scalars, ["n", *list(scalars)[:6]]) == ([6, 5], 7)
    with pytest.raises(ConfigurationError, match="dimension from a structural parameter"):
        scalar_variables(_md(("B", "Float64", 1, [None])))
