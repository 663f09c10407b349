"""Host: a plain C program (tests/support/c_host/c_host.c) with no Python in it, compiled here with
``cc``, loading the controller FMU's binary with dlopen and driving it through the FMI 2.0
C API for 1000 steps with sensor inputs read from a file.

Measured: with the environment ``cosim host-env`` prints (LD_PRELOAD of libpython) the
outputs equal the fmpy-driven ones and the project master's closed-loop command bit for
bit. Without it, dlopen fails with ``undefined symbol: _Py_NoneStruct``. With an
interpreter that cannot see numpy (a PYTHONHOME without site-packages, as in a virtual
environment) instantiation fails with ``No module named 'numpy'`` unless the FMU carries
the build-time package folders (cosim.build.host_paths.embed_python_paths). An FMU made
standalone (cosim.build.standalone.make_standalone: patchelf + a helper library) runs with no
environment variable at all.

The native controller (``flavour`` "native", docs/native-fmus.md) runs with no environment
variable and no libpython in the process: ``cosim host-env`` says nothing is needed, and its
outputs equal the fmpy-driven native controller and the native master's command bit for bit.
The tests of libpython, the embedded interpreter and its finalisation are about the pythonfmu
flavour alone (``python_only``); tests/native/test_native_hosts.py runs the native plant and
controller in this host under valgrind and the sanitizers.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from support.hosts import DELAY, SENSORS, STEP, STOP, experiment, master, python_only
from support.paths import SUPPORT

from cosim.build import standalone
from cosim.build.native import unpacked_binary_needs
from cosim.cli.host_env import add_parser as add_host_env
from cosim.engine.fmu_instance import FMUInstance
from cosim.interop import host_support

pytestmark = pytest.mark.integration

SOURCE = SUPPORT / "c_host" / "c_host.c"
OUTPUTS = ("actuator_force", "S", "r", "W_norm")
N_STEPS = round(STOP / STEP)


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) on this machine")
    exe = tmp_path_factory.mktemp("c_host") / "c_host"
    proc = subprocess.run([cc, "-O2", "-Wall", "-Werror", "-o", str(exe), str(SOURCE), "-ldl"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


@pytest.fixture(scope="module")
def loop(flavour_fmus):
    # The force held over each step, so that the master gives the controller the FMU's
    # default coupling_delay_steps = 1 (the C host sets Real parameters only).
    return master(flavour_fmus, experiment(), force_interpolation="hold")


@pytest.fixture(scope="module")
def sensor_file(loop, tmp_path_factory):
    path = tmp_path_factory.mktemp("inputs") / "sensors.csv"
    data = np.column_stack([loop.time[:-1]] + [loop.signals[n][:-1] for n in SENSORS])
    np.savetxt(path, data, delimiter=",", header=",".join(["time", *SENSORS]), comments="",
               fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def fmpy_driven(flavour_fmus, loop):
    """The same calls through fmpy's FMU2Slave (cosim.engine.fmu_instance): the outputs at
    t_0 ... t_n."""
    inst = FMUInstance(flavour_fmus["SuspensionController"], "controller")
    try:
        inst.initialize(0.0, STOP, {"tau_nominal": DELAY})
        in_vr, out_vr = inst.value_references(SENSORS), inst.value_references(OUTPUTS)
        rows = [inst.get_real(out_vr)]
        for k in range(N_STEPS):
            inst.set_real(in_vr, [loop.signals[n][k] for n in SENSORS])
            inst.do_step(k * STEP, STEP)
            rows.append(inst.get_real(out_vr))
    finally:
        inst.free()
    return np.array(rows)


def _clean_env(**extra) -> dict:
    """This process's environment without Python's variables and without the folders of
    virtual environments on PATH: an embedded interpreter looks its program name up on
    PATH, and a ``pyvenv.cfg`` next to what it finds would add that environment's
    site-packages (an activated venv would otherwise leak into the host)."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("PYTHON") and k not in ("LD_PRELOAD", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join(
        d for d in env.get("PATH", os.defpath).split(os.pathsep)
        if d and not (Path(d).parent / "pyvenv.cfg").exists())
    env.update(extra)
    return env


def _run(c_host, fmu: Path, sensors: Path, workdir: Path, env: dict):
    unzipped = workdir / "unzipped"
    shutil.rmtree(unzipped, ignore_errors=True)
    zipfile.ZipFile(fmu).extractall(unzipped)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    model = md.coSimulation.modelIdentifier
    out = workdir / "outputs.csv"
    cmd = [str(c_host), str(unzipped / "binaries" / "linux64" / f"{model}.so"), md.guid,
           (unzipped / "resources").as_uri(), str(sensors), str(out), repr(STEP), str(N_STEPS),
           ",".join(str(vr[n]) for n in SENSORS), ",".join(str(vr[n]) for n in OUTPUTS),
           f"{vr['tau_nominal']}={DELAY!r}"]
    proc = subprocess.run(cmd, env=env, cwd=workdir, capture_output=True, text=True, timeout=120)
    data = np.loadtxt(out, delimiter=",", skiprows=1) if proc.returncode == 0 else None
    return proc, data


@python_only
def test_without_libpython_the_c_host_cannot_load_the_fmu(c_host, fmus, sensor_file, tmp_path):
    proc, _ = _run(c_host, fmus["SuspensionController"], sensor_file, tmp_path, _clean_env())
    assert proc.returncode == 1
    assert "undefined symbol: _Py_NoneStruct" in proc.stderr


def test_c_host_with_host_env_equals_fmpy_and_the_master(c_host, flavour, flavour_fmus,
                                                         sensor_file, tmp_path, fmpy_driven,
                                                         loop):
    fmu = flavour_fmus["SuspensionController"]
    env = host_support.host_env(fmu)
    assert env.problems == []
    if flavour == "native":  # nothing to set: no LD_PRELOAD, no libpython in the process
        assert env.native and env.variables() == {}
        binary = _unpacked_binary(fmu, tmp_path / "needs")
        assert not any("python" in lib for lib in unpacked_binary_needs(binary))
    else:
        assert "LD_PRELOAD" in env.variables()
    proc, data = _run(c_host, fmu, sensor_file, tmp_path, _clean_env(**env.variables()))
    assert proc.returncode == 0, proc.stderr
    assert data.shape == (N_STEPS + 1, 1 + len(OUTPUTS))
    np.testing.assert_array_equal(data[:, 0], np.arange(N_STEPS + 1) * STEP)
    np.testing.assert_array_equal(data[:, 1:], fmpy_driven)
    np.testing.assert_array_equal(data[:, 1], loop.signals["actuator_force"])


def _unpacked_binary(fmu: Path, folder: Path) -> Path:
    zipfile.ZipFile(fmu).extractall(folder)
    model = read_model_description(str(fmu)).coSimulation.modelIdentifier
    return folder / "binaries" / "linux64" / f"{model}.so"


def _home_without_site_packages(root: Path) -> Path:
    """A PYTHONHOME with this Python's standard library but an empty site-packages: the
    embedded interpreter then sees no numpy, as with packages in a virtual environment."""
    stdlib = Path(sysconfig.get_path("stdlib"))
    lib = root / "lib" / stdlib.name
    lib.mkdir(parents=True)
    for entry in stdlib.iterdir():
        if entry.name != "site-packages":
            (lib / entry.name).symlink_to(entry)
    (lib / "site-packages").mkdir()
    return root


@python_only
def test_embedded_package_paths_replace_pythonpath(c_host, fmus, sensor_file, tmp_path,
                                                   fmpy_driven):
    home = _home_without_site_packages(tmp_path / "home")
    lib = standalone.libpython_path()
    env = _clean_env(LD_PRELOAD=str(lib), PYTHONHOME=str(home))
    plain = tmp_path / "plain"
    plain.mkdir()
    import importlib

    from cosim.build.fmus import FMU_SOURCES, build_script

    source = FMU_SOURCES["SuspensionController"]
    module = importlib.import_module(source.module)
    bare = build_script(Path(module.__file__), module.SuspensionController, source,
                        tmp_path / "bare", embed_paths=False)
    proc, _ = _run(c_host, bare, sensor_file, plain, env)
    assert proc.returncode == 1 and "No module named 'numpy'" in proc.stderr

    fmu = fmus["SuspensionController"]  # the same build with the paths embedded
    paths = host_support.host_env(fmu).embedded_paths
    assert paths and all(Path(p).is_dir() for p in paths)
    embedded = tmp_path / "embedded"
    embedded.mkdir()
    proc, data = _run(c_host, fmu, sensor_file, embedded, env)
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(data[:, 1:], fmpy_driven)
    assert "PYTHONPATH" not in host_support.host_env(fmu).variables()


@python_only
def test_standalone_fmu_needs_no_environment_variable(c_host, fmus, sensor_file, tmp_path,
                                                      fmpy_driven):
    why = standalone.standalone_tools()
    if why:
        pytest.skip(f"make_standalone cannot run here: {why}")
    fmu = tmp_path / "SuspensionController.fmu"
    shutil.copyfile(fmus["SuspensionController"], fmu)  # built with the paths embedded
    standalone.make_standalone(fmu)
    proc, data = _run(c_host, fmu, sensor_file, tmp_path, _clean_env())
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(data[:, 1:], fmpy_driven)
    assert host_support.host_env(fmu).variables() == {}
    # and it still runs in a Python host (libpython is already loaded there)
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []
    inst = FMUInstance(fmu, "standalone")
    try:
        inst.initialize(0.0, STOP, {"tau_nominal": DELAY})
        inst.do_step(0.0, STEP)
    finally:
        inst.free()


def test_host_env_command_prints_what_the_host_needs(flavour, flavour_fmus, capsys):
    import argparse

    parser = argparse.ArgumentParser(prog="cosim")
    handler = add_host_env(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["host-env", str(flavour_fmus["SuspensionController"])])
    assert handler(args) == 0
    text = capsys.readouterr().out
    if flavour == "native":
        assert "export" not in text
        assert "native FMU (needsExecutionTool=false): it needs only libc and libm" in text
        return
    assert f"export LD_PRELOAD={standalone.libpython_path()}" in text
    # The project's FMUs carry the numpy location (embed_python_paths at build time).
    assert "PYTHONPATH: not needed (the FMU appends" in text


_SITECUSTOMIZE = '''"""Imported by the embedded interpreter at start-up: leaves a mark when it
finalises."""
import atexit
import os


def _mark():
    with open(os.environ["FTSC_FINALISED_MARK"], "w") as fh:
        fh.write("finalised")


atexit.register(_mark)
'''


def _finalisation_env(tmp_path: Path, **extra) -> tuple[dict, Path]:
    """An environment whose embedded interpreter writes a mark file when Py_Finalize runs
    its atexit handlers (a sitecustomize module on PYTHONPATH)."""
    site_dir = tmp_path / "site"
    site_dir.mkdir()
    (site_dir / "sitecustomize.py").write_text(_SITECUSTOMIZE)
    mark = tmp_path / "finalised.txt"
    return _clean_env(PYTHONPATH=str(site_dir), FTSC_FINALISED_MARK=str(mark), **extra), mark


@python_only
@pytest.mark.parametrize("kind", ["host-env", "standalone"])
def test_a_c_host_that_starts_python_finalises_it_and_exits_0(c_host, fmus, sensor_file,
                                                               tmp_path, fmpy_driven, kind):
    """Without onLibraryUnload (cosim.build.exit_fix) the PyState's static destructor still
    finalises the interpreter the FMU started: no hang, no skipped finalisation, and no
    touch of freed memory inside the FMU binary (memcheck)."""
    from support.valgrind import memcheck

    fmu = fmus["SuspensionController"]
    extra = {}
    if kind == "standalone":
        why = standalone.standalone_tools()
        if why:
            pytest.skip(f"make_standalone cannot run here: {why}")
        fmu = tmp_path / "SuspensionController.fmu"
        shutil.copyfile(fmus["SuspensionController"], fmu)
        standalone.make_standalone(fmu)
    else:
        extra = host_support.host_env(fmu).variables()
    env, mark = _finalisation_env(tmp_path, **extra)
    proc, data = _run(c_host, fmu, sensor_file, tmp_path, env)
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(data[:, 1:], fmpy_driven)
    assert mark.read_text() == "finalised"

    mark.unlink()
    unzipped = tmp_path / "unzipped"  # as _run left it
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    binary = unzipped / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    cmd = [str(c_host), str(binary), md.guid, (unzipped / "resources").as_uri(), str(sensor_file),
           str(tmp_path / "memcheck_out.csv"), repr(STEP), "50",
           ",".join(str(vr[n]) for n in SENSORS), ",".join(str(vr[n]) for n in OUTPUTS),
           f"{vr['tau_nominal']}={DELAY!r}"]
    proc, errors = memcheck(cmd, tmp_path / "memcheck.xml", env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert mark.read_text() == "finalised"
    assert errors == [], "\n\n".join(map(str, errors))
