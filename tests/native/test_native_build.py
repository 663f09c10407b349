"""The native FMUs as files: what they declare, what they hold, what their binary needs, and
that a tool can rebuild the binary from the sources inside (checklist items 1 and 33)."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from support.native_fmi import NativeSlave

from cosim.build import native

pytestmark = pytest.mark.integration

#: Variable attributes that must be the same in both flavours.
ATTRIBUTES = ("name", "valueReference", "description", "causality", "variability", "initial",
              "type", "unit", "start", "min", "max")
#: The shared libraries a native FMU's binary may need.
ALLOWED_LIBRARIES = {"libc.so.6", "libm.so.6"}


def _variables(md) -> list[dict]:
    return [{a: getattr(v, a, None) for a in ATTRIBUTES} for v in md.modelVariables]


def _dependencies(md) -> list[tuple[str, list[str]]]:
    return [(o.variable.name, sorted(d.name for d in o.dependencies or []))
            for o in md.outputs]


def test_every_native_fmu_passes_fmpys_validator(native_fmus):
    for path in native_fmus.values():
        assert validate_fmu(str(path)) == []


def test_the_model_description_is_the_python_flavours_in_every_variable(native_fmus, fmus):
    for name, path in native_fmus.items():
        ours, theirs = read_model_description(str(path)), read_model_description(str(fmus[name]))
        assert _variables(ours) == _variables(theirs), name
        assert _dependencies(ours) == _dependencies(theirs), name
        assert [u.name for u in ours.unitDefinitions] == [u.name for u in theirs.unitDefinitions]
        cs, py = ours.coSimulation, theirs.coSimulation
        assert cs.modelIdentifier == py.modelIdentifier == name
        assert cs.needsExecutionTool is False and py.needsExecutionTool is True
        assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
        assert (cs.canHandleVariableCommunicationStepSize
                == py.canHandleVariableCommunicationStepSize)


def test_the_c_value_references_are_those_of_the_model_description(native_fmus):
    for path in native_fmus.values():
        with zipfile.ZipFile(path) as zf:
            header = zf.read(f"sources/{native.VARIABLES_HEADER}").decode()
        pairs = re.findall(r"^\s+(VR_\w+) = (\d+),$", header, re.MULTILINE)
        declared = {c_name: int(vr) for c_name, vr in pairs}
        md = read_model_description(str(path))
        assert declared == {native.c_identifier(v.name): v.valueReference
                            for v in md.modelVariables}


def test_the_sources_hold_every_file_the_binary_is_built_from(native_fmus):
    for name, path in native_fmus.items():
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
        sources = {n.removeprefix("sources/") for n in names if n.startswith("sources/")}
        expected = {p.name for p in native.c_files(name)} | set(native.FMI2_HEADERS)
        assert sources == expected | {native.VARIABLES_HEADER}
        listed = read_model_description(str(path)).buildConfigurations[0] \
            .sourceFileSets[0].sourceFiles
        assert sorted(listed) == sorted(s for s in sources if s.endswith(".c"))
        assert f"binaries/linux64/{name}.so" in names


def test_the_binary_needs_only_libc_and_libm(native_fmus, tmp_path):
    readelf = shutil.which("readelf")
    for name, path in native_fmus.items():
        binary = tmp_path / f"{name}.so"
        binary.write_bytes(zipfile.ZipFile(path).read(f"binaries/linux64/{name}.so"))
        needed = set(native.unpacked_binary_needs(binary))
        assert needed and needed <= ALLOWED_LIBRARIES, needed
        if readelf:
            out = subprocess.run([readelf, "-d", str(binary)], capture_output=True, text=True,
                                 check=True).stdout
            assert set(re.findall(r"\(NEEDED\)\s+Shared library: \[(.+)\]", out)) == needed


def test_the_python_fmus_carry_no_c(fmus):
    for path in fmus.values():
        names = zipfile.ZipFile(path).namelist()
        assert not [n for n in names if n.endswith((".c", ".h")) or "/native/" in n]


def _run(path, steps=300) -> np.ndarray:
    """Every Real output after each of ``steps`` steps with random Real inputs."""
    slave = NativeSlave(path)
    try:
        assert slave.start() == 0, slave.errors()
        rng = np.random.default_rng(7)
        ins = [slave.vr[v.name] for v in slave.md.modelVariables if v.causality == "input"]
        outs = [slave.vr[v.name] for v in slave.md.modelVariables
                if v.causality == "output" and v.type == "Real"]
        rows = []
        for k in range(steps):
            slave.fmu.setReal(ins, list(rng.normal(size=len(ins)) * 0.1))
            slave.fmu.doStep(k * 1e-3, 1e-3)
            rows.append(slave.fmu.getReal(outs))
        return np.array(rows)
    finally:
        slave.free()


@pytest.mark.parametrize("name", sorted(native.NATIVE_MODELS))
def test_fmpy_builds_the_binary_from_the_unpacked_sources_and_it_gives_the_same(
        native_fmus, tmp_path, name):
    pytest.importorskip("cmake", reason="the PyPI package cmake runs fmpy's build")
    from fmpy.build import build_platform_binary

    path = native_fmus[name]
    unzipped = tmp_path / "unzipped"
    zipfile.ZipFile(path).extractall(unzipped)
    binary = unzipped / "binaries" / "linux64" / f"{name}.so"
    binary.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "build")
    assert binary.is_file()
    rebuilt = tmp_path / "rebuilt.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", unzipped)
    shutil.move(rebuilt.with_suffix(".zip"), rebuilt)
    # Bitwise equal here (one compiler, baseline x86-64 has no fused multiply-add); another
    # compiler or a target with FMA could differ in the last bits, hence the tolerance.
    np.testing.assert_allclose(_run(rebuilt), _run(path), rtol=1e-12, atol=1e-12)
