"""The cross-built native binaries (``cosim build --fmus native --platforms all``) run, or
for macOS at least are what a Mac loads (issue 22, item 2).

* win64: the C test host, cross-built for Windows with the same ``zig cc``, runs each DLL
  under wine (Debian ``wine64``);
* aarch64-linux: the FMU's ``sources/`` compiled with ``zig cc -target
  aarch64-linux-gnu.2.17``, and the host, run under ``qemu-aarch64`` (Debian ``qemu-user``,
  ``libc6-arm64-cross``);
* darwin64: a Mach-O x86-64 dylib exporting every FMI 2.0 function and loading only
  libSystem (tests/support/binary_formats.py reads it).

The outputs of 1000 steps of random inputs are compared with those of the linux64 binary
(also zig-built, glibc 2.17) in the same host on this machine, to 1e-12 of each column's
peak (the bound of the plant against its Python core). Measured: aarch64 bitwise equal
(``-ffp-contract=off`` keeps clang from fusing a*b + c, which aarch64 could); win64 bitwise
except the controller's ``W_norm``, 1.4e-16 of its peak. The cause is ``exp``: the Windows C
library's (wine's here) differs from glibc's in the last bit for about 10 % of arguments
(19 254 of 200 000 random ones of exp(-0.3 x), x in [0, 100); sqrt agreed on all 200 000),
which reaches the weights of rules whose membership is tiny: the recorded W_hat[1],
W_hat[64] and the force stay bitwise equal, the norm over all 64 weights does not. Those
last bits also reach H, whose smallest eigenvalue is round-off near 0 with the paper's FLS:
lambda_min_H is compared to the back-to-back tests' absolute tolerance instead
(``cosim.interop.backtoback.LAMBDA_MIN_ATOL``, 1e-12; measured on win64: 5.5e-20 on a peak of
2.6e-18). Each test skips, saying why, where its tool is missing.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from elftools.elf.elffile import ELFFile
from elftools.elf.gnuversions import GNUVerNeedSection
from fmpy import read_model_description
from support.binary_formats import header_functions, kind, macho_dylibs, macho_exports
from support.paths import SUPPORT

from cosim.build import native
from cosim.build.native_fmi3 import FMI3_PLATFORMS, build_native3_fmu
from cosim.interop.backtoback import LAMBDA_MIN_ATOL

pytestmark = pytest.mark.integration

HOST = SUPPORT / "c_host" / "c_host.c"
H = 1e-3
N_STEPS = 1000
PORTS = {
    "SuspensionController": (("body_displacement", "body_velocity", "body_acceleration"),
                             ("actuator_force", "S", "r", "W_norm", "lambda_min_H", "W_hat[1]",
                              "W_hat[64]")),
    "QuarterCarPlant": (("actuator_force", "road_height", "road_velocity"),
                        ("body_displacement", "body_acceleration", "tire_force")),
}
TOLERANCE = 1e-12
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")
#: Names a wine prefix made beforehand (:func:`_wine_env`).
WINEPREFIX_VARIABLE = "COSIM_WINEPREFIX"


def _zig() -> list[str]:
    zig = native.zig_compiler()
    if zig is None:
        pytest.skip("the ziglang package (extra native-cross) is not installed")
    return zig


@pytest.fixture(scope="module")
def cross(tmp_path_factory):
    """``{name: unpacked FMU folder}`` of native FMUs with every FMI 2.0 platform's binary."""
    zig = _zig()
    if native.native_supported():
        pytest.skip(native.native_supported())
    root = tmp_path_factory.mktemp("cross")
    platforms = {p: [*zig, "-target", t] for p, (t, _) in native.FMI2_PLATFORMS.items()}
    return _unpacked(native.build_native_fmu, root, platforms)


def _unpacked(build, root: Path, platforms: dict) -> dict[str, Path]:
    """``{name: unpacked FMU folder}`` of every native model built by ``build`` for
    ``platforms``, two at a time (each zig compile is one process; the CI machine has two
    cores and pytest keeps one busy)."""
    def one(name):
        fmu = build(name, root / "fmus", platforms=platforms)
        zipfile.ZipFile(fmu).extractall(root / name)
        return name, root / name

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(one, native.NATIVE_MODELS))


def _wine_env(tmp_path_factory) -> dict[str, str]:
    """The environment of a wine run: the prefix ``$COSIM_WINEPREFIX`` names (.ci/run makes
    it with ``wineboot --init`` while pip installs, a few minutes on a fresh machine), else
    one in this session's temporary folder (made by the first run)."""
    prefix = os.environ.get(WINEPREFIX_VARIABLE) or str(tmp_path_factory.getbasetemp()
                                                        / "wineprefix")
    return {**os.environ, "WINEDEBUG": "-all", "WINEARCH": "win64", "WINEPREFIX": prefix}


def _host(out: Path, compiler: list[str], *link: str) -> Path:
    proc = subprocess.run([*compiler, "-O2", "-Wall", "-Werror", "-o", str(out), str(HOST),
                           *link], check=False, capture_output=True, text=True, cwd=out.parent)
    assert proc.returncode == 0, proc.stderr
    return out


def _inputs(path: Path, name: str) -> None:
    rng = np.random.default_rng(22)
    scale = [0.02, 0.2, 2.0] if name == "SuspensionController" else [300.0, 0.01, 0.2]
    data = rng.normal(size=(N_STEPS, 3)) * scale
    np.savetxt(path, np.column_stack([np.arange(N_STEPS) * H, data]), delimiter=",",
               header=",".join(["time", *PORTS[name][0]]), comments="", fmt="%.17g")


def _run(prefix: list[str], host: Path, binary: Path, folder: Path, work: Path,
         env: dict | None = None, path=str) -> np.ndarray:
    """The recorded outputs of ``host`` driving ``binary``; ``path`` spells file names for
    the host (a Windows host under wine gets ``Z:\\...``)."""
    md = read_model_description(str(folder / "modelDescription.xml"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins, outs = PORTS[md.coSimulation.modelIdentifier]
    fmi3 = md.fmiVersion == "3.0"
    if fmi3:  # the host reads scalars; W_hat[k] is an element of the array W_hat
        outs = tuple(o for o in outs if "[" not in o)
    _inputs(work / "inputs.csv", md.coSimulation.modelIdentifier)
    out_csv = work / "outputs.csv"
    out_csv.unlink(missing_ok=True)
    cmd = [*prefix, str(host), *(["--fmi3"] if fmi3 else []), path(binary), md.guid,
           (folder / "resources").as_uri(),
           path(work / "inputs.csv"), path(out_csv), repr(H), str(N_STEPS),
           ",".join(str(vr[i]) for i in ins), ",".join(str(vr[o]) for o in outs)]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=600,
                          env=env, cwd=work)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return np.loadtxt(out_csv, delimiter=",", skiprows=1)


@pytest.fixture(scope="module")
def linux64(cross, tmp_path_factory):
    """``{name: outputs}`` of the linux64 binaries in the host built by the system cc."""
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no system C compiler (cc) for the reference host")
    work = tmp_path_factory.mktemp("linux64")
    host = _host(work / "c_host", [cc], "-ldl")
    # Run: the plant and the controller (PORTS); the delay and the road player are built
    # for every platform and checked as files by the tests over ``cross``.
    return {name: _run([], host, folder / "binaries" / "linux64" / f"{name}.so", folder, work)
            for name, folder in cross.items() if name in PORTS}


def _assert_close(out: np.ndarray, reference: np.ndarray, name: str, platform: str) -> None:
    """Equal to ``TOLERANCE`` of each column's peak, lambda_min(H) to ``LAMBDA_MIN_ATOL``
    (see the module docstring)."""
    assert out.shape == reference.shape
    peak = np.maximum(np.max(np.abs(reference), axis=0), np.finfo(float).tiny)
    difference = np.max(np.abs(out - reference), axis=0)
    error = difference / peak
    print(f"{platform} {name}: largest difference / peak per column {error.tolist()}")
    if "lambda_min_H" in PORTS[name][1]:  # column 0 is the time
        lam = 1 + PORTS[name][1].index("lambda_min_H")
        print(f"{platform} {name}: lambda_min_H peak {peak[lam]:.3g}, largest difference "
              f"{difference[lam]:.3g}")
        assert difference[lam] <= LAMBDA_MIN_ATOL, difference[lam]
        error[lam] = 0.0
    assert np.all(error <= TOLERANCE), error


def test_each_fmu_holds_the_three_platforms_binaries(cross):
    for name, folder in cross.items():
        found = {p.parent.name: kind(p.read_bytes())
                 for p in (folder / "binaries").glob("*/*")}
        assert found == {"linux64": ("ELF", "x86_64"), "win64": ("PE32+ DLL", "x86_64"),
                         "darwin64": ("Mach-O dylib", "x86_64")}, name


def _glibc_versions(binary: Path) -> set[tuple[int, ...]]:
    with open(binary, "rb") as fh:
        versions = set()
        for section in ELFFile(fh).iter_sections():
            if isinstance(section, GNUVerNeedSection):
                for _, auxiliaries in section.iter_versions():
                    versions |= {tuple(int(x) for x in aux.name[6:].split("."))
                                 for aux in auxiliaries if aux.name.startswith("GLIBC_")}
        return versions


def test_linux64_needs_no_glibc_newer_than_2_17(cross):
    for name, folder in cross.items():
        binary = folder / "binaries" / "linux64" / f"{name}.so"
        versions = _glibc_versions(binary)
        assert versions and max(versions) <= (2, 17), (name, sorted(versions))
        assert set(native.unpacked_binary_needs(binary)) <= {"libc.so.6", "libm.so.6"}


def test_darwin64_is_a_dylib_exporting_every_fmi2_function(cross):
    functions = header_functions(native.fmi2_header_dir() / "fmi2Functions.h", "fmi2")
    assert len(functions) == 44  # the FMI 2.0 standard's count: CS, ME and common
    for name, folder in cross.items():
        data = (folder / "binaries" / "darwin64" / f"{name}.dylib").read_bytes()
        exports = macho_exports(data)
        assert set(functions) <= exports, sorted(set(functions) - exports)
        assert not {e for e in exports if not e.startswith(("fmi2", "_"))}, sorted(exports)
        assert macho_dylibs(data) == ["/usr/lib/libSystem.B.dylib"]


@pytest.fixture(scope="module")
def win64_host(tmp_path_factory) -> tuple[str, Path]:
    """``(wine, the C host built for Windows)``; a fixture, so that the durations pytest
    prints tell the host's build (setup) from the runs under wine (call)."""
    wine = shutil.which("wine") or shutil.which("wine64")
    if wine is None:
        pytest.skip("wine is not installed (Debian wine64)")
    work = tmp_path_factory.mktemp("win64_host")
    return wine, _host(work / "c_host.exe", [*_zig(), "-target", "x86_64-windows-gnu"])


@pytest.mark.parametrize("name", sorted(PORTS))
def test_win64_under_wine_equals_linux64(cross, linux64, win64_host, tmp_path_factory, name):
    wine, host = win64_host
    work = tmp_path_factory.mktemp(f"win64_{name}")
    env = _wine_env(tmp_path_factory)
    folder = cross[name]
    out = _run([wine], host, folder / "binaries" / "win64" / f"{name}.dll", folder, work, env,
               path=lambda p: "Z:" + str(p).replace("/", "\\"))
    _assert_close(out, linux64[name], name, "win64")


@pytest.mark.parametrize("name", sorted(PORTS))
def test_aarch64_linux_under_qemu_equals_linux64(cross, linux64, tmp_path, name):
    qemu = shutil.which("qemu-aarch64")
    if qemu is None or not (AARCH64_SYSROOT / "lib" / "libc.so.6").exists():
        pytest.skip("qemu-aarch64 or the aarch64 C library is not installed (Debian "
                    "qemu-user, libc6-arm64-cross)")
    target = [*_zig(), "-target", "aarch64-linux-gnu.2.17"]
    folder = cross[name]
    sources = folder / "sources"
    binary = tmp_path / f"{name}.so"
    native.compile_binary(sources, sorted(p.name for p in sources.glob("*.c")), binary,
                          compiler=target)
    assert kind(binary.read_bytes()) == ("ELF", "aarch64")
    host = _host(tmp_path / "c_host", target, "-ldl")
    out = _run([qemu, "-L", str(AARCH64_SYSROOT)], host, binary, folder, tmp_path)
    _assert_close(out, linux64[name], name, "aarch64")


# -- FMI 3.0: the five platform tuples --------------------------------------------------

FMI3_KINDS = {"x86_64-linux": ("ELF", "x86_64"), "aarch64-linux": ("ELF", "aarch64"),
              "x86_64-windows": ("PE32+ DLL", "x86_64"),
              "x86_64-darwin": ("Mach-O dylib", "x86_64"),
              "aarch64-darwin": ("Mach-O dylib", "arm64")}
#: The FMI 2.0 outputs an FMI 3.0 run is compared with (its scalars: no W_hat element).
SCALARS = {name: [i for i, o in enumerate(outs, start=1) if "[" not in o]
           for name, (_, outs) in PORTS.items()}


@pytest.fixture(scope="module")
def cross3(tmp_path_factory):
    """``{name: unpacked FMU folder}`` of FMI 3.0 FMUs with every platform tuple's binary."""
    zig = _zig()
    if native.native_supported():
        pytest.skip(native.native_supported())
    root = tmp_path_factory.mktemp("cross3")
    platforms = {p: [*zig, "-target", t] for p, (t, _) in FMI3_PLATFORMS.items()}
    return _unpacked(build_native3_fmu, root, platforms)


def _fmi2_scalars(linux64: dict, name: str) -> np.ndarray:
    return linux64[name][:, [0, *SCALARS[name]]]


def test_each_fmi3_fmu_holds_the_five_platforms_binaries(cross3):
    for name, folder in cross3.items():
        found = {p.parent.name: kind(p.read_bytes())
                 for p in (folder / "binaries").glob("*/*")}
        assert found == FMI3_KINDS, name


def test_both_darwin_dylibs_export_every_fmi3_function(cross3):
    functions = header_functions(native.fmi2_header_dir() / "fmi3Functions.h", "fmi3")
    assert len(functions) > 70 and {"fmi3InstantiateCoSimulation", "fmi3DoStep",
                                    "fmi3GetFloat64", "fmi3SerializeFMUState"} <= set(functions)
    for name, folder in cross3.items():
        for platform in ("x86_64-darwin", "aarch64-darwin"):
            data = (folder / "binaries" / platform / f"{name}.dylib").read_bytes()
            assert set(functions) <= macho_exports(data), (name, platform)
            assert macho_dylibs(data) == ["/usr/lib/libSystem.B.dylib"]


@pytest.mark.parametrize("name", sorted(PORTS))
def test_fmi3_x86_64_linux_in_the_c_host_equals_fmi2(cross3, linux64, tmp_path, name):
    cc = shutil.which("cc")
    host = _host(tmp_path / "c_host", [cc], "-ldl")
    folder = cross3[name]
    out = _run([], host, folder / "binaries" / "x86_64-linux" / f"{name}.so", folder, tmp_path)
    np.testing.assert_array_equal(out, _fmi2_scalars(linux64, name))


@pytest.mark.parametrize("name", sorted(PORTS))
def test_fmi3_aarch64_linux_under_qemu_equals_fmi2(cross3, linux64, tmp_path, name):
    qemu = shutil.which("qemu-aarch64")
    if qemu is None or not (AARCH64_SYSROOT / "lib" / "libc.so.6").exists():
        pytest.skip("qemu-aarch64 or the aarch64 C library is not installed (Debian "
                    "qemu-user, libc6-arm64-cross)")
    host = _host(tmp_path / "c_host", [*_zig(), "-target", "aarch64-linux-gnu.2.17"], "-ldl")
    folder = cross3[name]
    out = _run([qemu, "-L", str(AARCH64_SYSROOT)], host,
               folder / "binaries" / "aarch64-linux" / f"{name}.so", folder, tmp_path)
    _assert_close(out, _fmi2_scalars(linux64, name), name, "FMI 3 aarch64")


@pytest.mark.parametrize("name", sorted(PORTS))
def test_fmi3_x86_64_windows_under_wine_equals_fmi2(cross3, linux64, win64_host,
                                                    tmp_path_factory, name):
    wine, host = win64_host
    work = tmp_path_factory.mktemp(f"win3_{name}")
    env = _wine_env(tmp_path_factory)
    folder = cross3[name]
    out = _run([wine], host, folder / "binaries" / "x86_64-windows" / f"{name}.dll", folder,
               work, env, path=lambda p: "Z:" + str(p).replace("/", "\\"))
    _assert_close(out, _fmi2_scalars(linux64, name), name, "FMI 3 x86_64-windows")
