"""The FMUs as guests in other people's processes (checklist items 30-32).

* Exit: the native library carries the exit fix (cosim.build.exit_fix); under valgrind a host
  that loads all four FMUs, steps, frees them and exits touches no freed memory inside an
  FMU binary, while a build without the fix does (the test can see the bug).
* Isolation (cosim.build.isolation): two builds that differ in code, in either order in one
  process, each give what they give alone; a host that imported packages of the same names
  first; builds mixed in one closed loop (each FMU replayed alone afterwards); four
  instances of one FMU interleaved and from four threads.
* Failures: with fmpy's own defaults every FMU runs to its stop time, and a refused
  parameter raises (fmi2Fatal) with a message naming it; freeing after that is safe.

Every host here is a fresh process outside the repository (tests/dropin_host.py).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from support.paths import SUPPORT
from support.valgrind import memcheck

from cosim.build import exit_fix
from cosim.build.fmus import FMU_SOURCES, build_fmu, build_script, package_dir
from cosim.build.isolation import PREFIX_PATTERN, build_prefix
from cosim.engine.controllers import make_controller
from cosim.engine.delay import coupling_steps_for
from cosim.engine.experiment import Experiment
from cosim.engine.fmu_instance import FMUInstance
from cosim.engine.master import run
from cosim.roads import BumpRoad

pytestmark = pytest.mark.integration

HOST = SUPPORT / "dropin_host.py"
#: The line of fmu_common/slave.py that the variant build changes: every Real output of
#: every FMU of that build is 1.5 times what build A gives.
VARIANT_FROM = "        return getter()\n"
VARIANT_TO = "        return [1.5 * v for v in getter()]\n"
PACKAGES = ("fmu_common", "fmu_controller", "fmu_plant", "fmu_road", "fmu_delay",
            "fmu_baseline")


def fresh_env(tmp: Path) -> dict:
    """The environment of a fresh host process whose temporary folders (fmpy extracts
    FMUs into them and keeps them after a failure) stay inside the test's folder."""
    return {**os.environ, "TMPDIR": str(tmp)}


def host(*args, cwd, timeout=300) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, str(HOST), *map(str, args)], cwd=cwd,
                          env=fresh_env(cwd), capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.fixture(scope="module")
def variant(tmp_path_factory):
    """Build B: the project's sources with one changed line in fmu_common."""
    root = tmp_path_factory.mktemp("variant_src")
    for pkg in PACKAGES:
        shutil.copytree(package_dir(pkg), root / pkg,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    slave = root / "fmu_common" / "slave.py"
    text = slave.read_text()
    assert text.count(VARIANT_FROM) == 1
    slave.write_text(text.replace(VARIANT_FROM, VARIANT_TO))
    out = tmp_path_factory.mktemp("variant_fmus")
    return {name: build_fmu(name, out, source_root=root) for name in FMU_SOURCES}


# -- 1. exit -------------------------------------------------------------------------------

def test_every_built_binary_carries_the_exit_fix(fmus):
    for name, path in fmus.items():
        with zipfile.ZipFile(path) as zf:
            data = zf.read(f"binaries/linux64/{name}.so")
        assert exit_fix.fini_array(data)[0] == ["__do_global_dtors_aux"]


def test_the_fix_refuses_a_library_it_was_not_made_for():
    import pythonfmu

    lib = Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"
    data = lib.read_bytes()
    functions, offset = exit_fix.fini_array(data)
    assert functions == list(exit_fix.EXPECTED_FINI)
    broken = bytearray(data)
    broken[offset:offset + 8] = (24).to_bytes(8, "little")  # a fini array of three entries
    with pytest.raises(exit_fix.ExitFixError, match="fini array holds"):
        exit_fix.patch_exit_handler(bytes(broken), "test.so")


def test_no_touch_of_freed_memory_when_a_host_with_all_four_fmus_exits(fmus, tmp_path):
    proc, errors = memcheck([sys.executable, str(HOST), "lifecycle", *fmus.values()],
                            tmp_path / "memcheck.xml", env=fresh_env(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "lifecycle done" in proc.stdout
    assert errors == [], "\n\n".join(map(str, errors))


def test_freeing_after_a_refused_parameter_is_safe_under_memcheck(fmus, tmp_path):
    proc, errors = memcheck([sys.executable, str(HOST), "fatal-free",
                             fmus["SuspensionController"], "Gamma", "-5"],
                            tmp_path / "memcheck.xml", env=fresh_env(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "refused with status 4" in proc.stdout and "fatal-free done" in proc.stdout
    assert errors == [], "\n\n".join(map(str, errors))


def test_memcheck_sees_the_exit_bug_in_a_build_without_the_fix(tmp_path):
    """The check above can fail: pythonfmu's library as it ships writes freed memory."""
    import importlib

    source = FMU_SOURCES["RoadPlayer"]
    module = importlib.import_module(source.module)
    stock = build_script(Path(module.__file__), module.RoadPlayer, source, tmp_path / "stock",
                         exit_fix=False)
    proc, errors = memcheck([sys.executable, str(HOST), "lifecycle", stock],
                            tmp_path / "memcheck.xml", env=fresh_env(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert any(e.kind == "InvalidRead" and e.frames[0][0] == "finalizePythonInterpreter"
               for e in errors), "\n\n".join(map(str, errors)) or "no error"


# -- 2. isolation ----------------------------------------------------------------------------

def test_the_modules_of_an_fmu_carry_its_build_prefix(fmus, tmp_path):
    for name, path in fmus.items():
        prefix = build_prefix(path)
        assert prefix is not None and PREFIX_PATTERN.match(prefix)
        host("modules", tmp_path / "m.json", path, cwd=tmp_path)
        seen = json.loads((tmp_path / "m.json").read_text())
        ours = [m for m, f in seen["files"].items() if f and f.startswith(seen["unzipped"])]
        assert ours and all(m.startswith(prefix) for m in ours), ours
        stray = [m for m in seen["added"] if not m.startswith(prefix)
                 and m.split(".")[0] not in sys.stdlib_module_names]
        assert stray == [], f"{name} left {stray} in sys.modules"
        guid = read_model_description(str(path)).guid
        assert guid.replace("-", "").startswith(prefix[5:])


def test_two_builds_differing_in_code_each_run_their_own_in_one_process(fmus, variant,
                                                                        tmp_path):
    a, b = fmus["SuspensionController"], variant["SuspensionController"]
    assert build_prefix(a) != build_prefix(b)
    runs = {}
    for key, paths in {"a": [a], "b": [b], "ab": [a, b], "ba": [b, a]}.items():
        host("open-loop", tmp_path / f"{key}.npy", *paths, cwd=tmp_path)
        runs[key] = np.load(tmp_path / f"{key}.npy")
    alone_a, alone_b = runs["a"][0], runs["b"][0]
    np.testing.assert_allclose(alone_b, 1.5 * alone_a, rtol=1e-14)  # B runs other code
    for key, order in (("ab", (alone_a, alone_b)), ("ba", (alone_b, alone_a))):
        np.testing.assert_array_equal(runs[key][0], order[0])
        np.testing.assert_array_equal(runs[key][1], order[1])


def _fake_packages(folder: Path) -> Path:
    """A host's own packages named like the FMU's: importing any of them instead of the
    FMU's code would break the FMU (no TableSlave, no Fmi2Slave)."""
    for name in ("fmu_common", "fmu_controller", "pythonfmu"):
        (folder / name).mkdir(parents=True)
        (folder / name / "__init__.py").write_text(f'"""The host\'s own {name}."""\n')
    (folder / "suspension_controller_slave.py").write_text('"""The host\'s own module."""\n')
    return folder


def test_a_host_with_packages_of_the_same_names_runs_the_fmus_own_code(fmus, tmp_path):
    fmu = fmus["SuspensionController"]
    fakes = _fake_packages(tmp_path / "host_packages")
    host("open-loop", tmp_path / "alone.npy", fmu, cwd=tmp_path)
    host("--preimport", fakes, "open-loop", tmp_path / "host.npy", fmu, cwd=tmp_path)
    np.testing.assert_array_equal(np.load(tmp_path / "host.npy"),
                                  np.load(tmp_path / "alone.npy"))
    host("--preimport", fakes, "modules", tmp_path / "m.json", fmu, cwd=tmp_path)
    still = json.loads((tmp_path / "m.json").read_text())["preimported"]
    assert set(still) == {"fmu_common", "fmu_controller", "pythonfmu",
                          "suspension_controller_slave"}
    assert all(f.startswith(str(fakes)) for f in still.values())  # the host's stay the host's


def _replay(kind: str, fmu: Path, parameters: dict, inputs: np.ndarray, watched: list[str],
            tmp_path: Path) -> np.ndarray:
    data = tmp_path / f"{kind}_in.npz"
    np.savez(data, parameters=json.dumps(parameters), inputs=inputs, watched=np.array(watched))
    host(f"replay-{kind}", data, tmp_path / f"{kind}_out.npy", fmu, cwd=tmp_path)
    return np.load(tmp_path / f"{kind}_out.npy")


def test_builds_mixed_in_one_closed_loop_each_behave_as_alone(fmus, variant, tmp_path):
    """Plant of build A, controller of build B, with build A's controller loaded and
    stepped in the same process; then each FMU alone, fed what the loop fed it."""
    exp = Experiment(road=BumpRoad(), stop_time=0.3, step=1e-3, delay=0.04)
    plant_set, ctrl_set = {"x1_0": 0.05}, {"tau_nominal": 0.04}
    with FMUInstance(fmus["SuspensionController"], "other") as other:
        other.initialize(0.0, 1.0, {})
        other.do_step(0.0, 1e-3)
        controller = make_controller("ft", variant["SuspensionController"], exp.delay, ctrl_set)
        result = run(fmus["QuarterCarPlant"], exp, controller=controller,
                     plant_parameters=plant_set, controller_outputs=[])
        other.do_step(1e-3, 1e-3)
    assert result.success, result.message
    s = result.signals
    sensors = ["body_displacement", "body_velocity", "body_acceleration"]
    n = len(result.time) - 1
    plant_in = np.column_stack([s["road_height"][:n], s["road_velocity"][:n],
                                s["actuator_force_delayed"][:n],
                                s["actuator_force_delayed_rate"][:n]])
    plant_out = _replay("plant", fmus["QuarterCarPlant"], plant_set, plant_in, sensors,
                        tmp_path)
    np.testing.assert_array_equal(plant_out, np.column_stack([s[n_] for n_ in sensors]))
    ctrl_in = np.column_stack([s[n_][:n] for n_ in sensors])
    # What the master gave the controller: its parameters, and the coupling delay that
    # matches the force as a line over each step (cosim.engine.delay.coupling_steps_for).
    ctrl_params = {**{k: v for k, v in controller.parameters.items() if isinstance(v, float)},
                   "coupling_delay_steps": coupling_steps_for(True)}
    ctrl_out = _replay("controller", variant["SuspensionController"], ctrl_params, ctrl_in,
                       ["actuator_force"], tmp_path)
    np.testing.assert_array_equal(ctrl_out[:, 0], s["actuator_force"])


def test_four_fmus_of_two_builds_mixed_in_one_ssp(fmus, variant, tmp_path):
    """fmpy.ssp with the road and delay of build B, controller and plant of build A: the
    road's output is build B's (1.5 times A's, no input), the controller's is what it gives
    alone for the sensor values the SSP fed it."""
    from cosim.interop.ssp import export_ssp, loop_spec
    from cosim.interop.ssp_hosts import run_fmpy_ssp

    exp = Experiment(road=BumpRoad(), stop_time=0.2, step=1e-3, delay=0.04)
    mix = {"RoadPlayer": variant["RoadPlayer"], "InputDelay": variant["InputDelay"],
           "SuspensionController": fmus["SuspensionController"],
           "QuarterCarPlant": fmus["QuarterCarPlant"]}
    spec = loop_spec(exp)
    ssp = export_ssp(tmp_path / "mix.ssp", spec, mix)
    r = run_fmpy_ssp(ssp, exp.stop_time, exp.step)
    from fmu_road.road_profile import RoadPlayerParameters, RoadProfile

    profile = RoadProfile(RoadPlayerParameters())
    expected = np.array([profile.sample(k)[0] for k in range(1, exp.n_steps + 1)])
    np.testing.assert_array_equal(r["road.road_height"], 1.5 * expected)
    sensors = ["body_displacement", "body_velocity", "body_acceleration"]
    # fmpy.ssp starts every connector at 0; row k holds the values at t_{k+1}.
    fed = np.vstack([np.zeros(3), np.column_stack([r[f"plant.{n_}"] for n_ in sensors])[:-1]])
    alone = _replay("controller", fmus["SuspensionController"], spec.controller_parameters,
                    fed, ["actuator_force"], tmp_path)
    np.testing.assert_array_equal(alone[1:, 0], r["controller.actuator_force"])


def test_four_controllers_one_per_wheel_interleaved_and_threaded_equal_each_alone(fmus,
                                                                                   tmp_path):
    host("wheels", tmp_path / "wheels.npz", fmus["SuspensionController"], cwd=tmp_path)
    runs = np.load(tmp_path / "wheels.npz")
    assert len({tuple(row[-3:]) for row in runs["alone"]}) == 4  # four different wheels
    np.testing.assert_array_equal(runs["interleaved"], runs["alone"])
    np.testing.assert_array_equal(runs["threaded"], runs["alone"])


# -- 3. failures a host can see with its importer's defaults -----------------------------------

@pytest.mark.parametrize("model", sorted(FMU_SOURCES))
def test_every_fmu_runs_to_its_stop_time_under_fmpy_cli_defaults(fmus, model, tmp_path):
    path = fmus[model]
    stop = float(read_model_description(str(path)).defaultExperiment.stopTime)
    proc = subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(path),
                           "--output-file", "out.csv"], cwd=tmp_path, env=fresh_env(tmp_path),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    times = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1, usecols=0, ndmin=1)
    assert times[-1] == pytest.approx(stop) and len(times) > 500


_API_DEFAULTS = """
import sys, fmpy
r = fmpy.simulate_fmu(sys.argv[1])
print(repr(float(r['time'][-1])), len(r))
"""


@pytest.mark.parametrize("model", sorted(FMU_SOURCES))
def test_every_fmu_runs_to_its_stop_time_under_fmpy_api_defaults(fmus, model, tmp_path):
    path = fmus[model]
    stop = float(read_model_description(str(path)).defaultExperiment.stopTime)
    proc = subprocess.run([sys.executable, "-c", _API_DEFAULTS, str(path)], cwd=tmp_path,
                          env=fresh_env(tmp_path), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    last, rows = proc.stdout.split()
    assert float(last) == pytest.approx(stop) and int(rows) > 500


@pytest.mark.parametrize("model,name,value,fragment", [
    ("SuspensionController", "Gamma", "-5", "Gamma = -5.0 is out of range"),
    ("SuspensionController", "kappa", "0", "kappa = 0.0 is out of range"),
    ("SuspensionController", "law", "xyz", "law = 'xyz'"),
    ("SuspensionController", "coupling_delay_steps", "-1", "coupling_delay_steps = -1"),
    ("QuarterCarPlant", "m_s", "-600", "m_s = -600.0"),
    ("InputDelay", "delay", "-0.01", "delay = -0.01"),
    ("RoadPlayer", "length", "0", "length = 0.0 is out of range"),
    ("BaselineController", "alpha", "2", "alpha = 2.0 is out of range"),
])
def test_a_refused_parameter_fails_the_fmpy_cli_with_the_reason(fmus, model, name, value,
                                                                 fragment, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "fmpy", "simulate",
                           str(fmus[model]), "--start-values", name, value, "--debug-logging",
                           "--output-file", "out.csv"], cwd=tmp_path, env=fresh_env(tmp_path),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert "fmi2ExitInitializationMode failed with status 4 (fatal)" in proc.stderr
    assert fragment in proc.stdout + proc.stderr
    assert not (tmp_path / "out.csv").exists()


def test_a_refused_parameter_raises_in_fmpy_simulate_fmu(fmus, tmp_path):
    from fmpy import extract, simulate_fmu
    from fmpy.fmi1 import FMICallException

    unzipped = extract(str(fmus["SuspensionController"]), unzipdir=str(tmp_path / "fmu"))
    with pytest.raises(FMICallException) as info:  # fmpy then leaves the instance unfreed
        simulate_fmu(unzipped, start_values={"Gamma": -5.0})
    assert info.value.status == 4
