"""``cosim build --fmus python|native|both``: where each flavour goes, and what happens when
no C compiler is found."""

from __future__ import annotations

import subprocess
import sys

import pytest

import cosim.cli.build
from cosim.build import native
from cosim.cli.main import main


@pytest.mark.integration
def test_native_only_goes_into_dir_native(tmp_path):
    if native.native_supported():
        pytest.skip(native.native_supported())
    proc = subprocess.run([sys.executable, "-m", "cosim", "build", "--fmus", "native", "--out",
                           "fmus"], cwd=tmp_path, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "fmus" / "native").iterdir()) == [
        f"{name}.fmu" for name in sorted(native.NATIVE_MODELS)]
    assert not list((tmp_path / "fmus").glob("*.fmu"))


@pytest.mark.integration
def test_vehicle_full_builds_the_vehicle_plant_too_and_a_run_finds_it(tmp_path, capsys):
    if native.native_supported():
        pytest.skip(native.native_supported())
    fmus = tmp_path / "fmus"
    assert main(["build", "--vehicle", "full", "--fmus", "native", "--fmi", "3", "--out",
                 str(fmus)]) == 0
    assert "VehicleRidePlant (native, FMI 3, x86_64-linux)" in capsys.readouterr().out
    assert sorted(p.name for p in (fmus / "native-fmi3").iterdir()) == [
        f"{name}.fmu" for name in sorted([*native.NATIVE_MODELS, "VehicleRidePlant"])]
    assert main(["run", "--vehicle", "full", "--fmu-dir", str(fmus), "--fmus", "native",
                 "--fmi", "3", "--stop-time", "0.05", "--no-plot", "-q", "--out",
                 str(tmp_path / "run")]) == 0
    assert main(["run", "--vehicle", "full", "--fmu-dir", str(fmus), "--fmus", "native",
                 "--out", str(tmp_path / "run2")]) == 2  # no FMI 2.0 vehicle was built
    assert "cosim build --vehicle full --fmus native" in capsys.readouterr().err


@pytest.fixture
def no_compiler(monkeypatch):
    monkeypatch.setattr(native, "find_compiler", lambda: None)
    built = []
    monkeypatch.setattr(cosim.cli.build, "build_all", lambda out: built.append(out) or {})
    return built


def test_without_a_compiler_the_default_says_so_in_one_line_and_builds_python(
        no_compiler, tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [("cosim build: no C compiler found (neither cc nor the ziglang package). "
                      "Building the Python flavour only.")]
    assert no_compiler == [str(tmp_path)]
    assert not (tmp_path / "native").exists()


def test_asking_for_native_without_a_compiler_is_a_clear_error(no_compiler, tmp_path, capsys):
    assert main(["build", "--fmus", "native", "--out", str(tmp_path)]) == 2
    assert "--fmus native: no C compiler found" in capsys.readouterr().err
    assert no_compiler == []


@pytest.fixture
def no_zig(monkeypatch):
    """No ziglang; the native build is recorded instead of run."""
    monkeypatch.setattr(native, "zig_compiler", lambda: None)
    calls = []
    monkeypatch.setattr(cosim.cli.build, "build_native_all",
                        lambda out, platforms: calls.append((out, platforms)) or {})
    return calls


def test_all_platforms_without_ziglang_builds_the_running_one_and_names_the_rest(
        no_zig, tmp_path, capsys):
    if native.native_supported():
        pytest.skip(native.native_supported())
    assert main(["build", "--fmus", "native", "--platforms", "all", "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "cosim build: the ziglang package (extra native-cross) is not installed: built "
        "linux64, left out win64, darwin64."]
    assert no_zig == [(tmp_path / "native", {"linux64": None})]


def test_an_unknown_platform_is_a_clear_error(tmp_path, capsys):
    if native.native_supported():
        pytest.skip(native.native_supported())
    assert main(["build", "--fmus", "native", "--platforms", "linux64,win32",
                 "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "win32 is not a platform" in err and "linux64, win64, darwin64" in err


def test_with_ziglang_every_platform_gets_its_zig_target(monkeypatch):
    monkeypatch.setattr(native, "zig_compiler", lambda: ["zig", "cc"])
    chosen, left_out = native.select_platforms("all", native.FMI2_PLATFORMS, "linux64")
    assert left_out == []
    assert chosen == {"linux64": ["zig", "cc", "-target", "x86_64-linux-gnu.2.17"],
                      "win64": ["zig", "cc", "-target", "x86_64-windows-gnu"],
                      "darwin64": ["zig", "cc", "-target", "x86_64-macos"]}


def test_fmi3_without_ziglang_names_the_four_tuples_left_out(monkeypatch, tmp_path, capsys):
    if native.native_supported():
        pytest.skip(native.native_supported())
    monkeypatch.setattr(native, "zig_compiler", lambda: None)
    calls = []
    monkeypatch.setattr(cosim.cli.build, "build_native3_all",
                        lambda out, platforms: calls.append((out, platforms)) or {})
    assert main(["build", "--fmus", "native", "--fmi", "3", "--platforms", "all",
                 "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "cosim build: the ziglang package (extra native-cross) is not installed: built "
        "x86_64-linux, left out aarch64-linux, x86_64-windows, x86_64-darwin, aarch64-darwin."]
    assert calls == [(tmp_path / "native-fmi3", {"x86_64-linux": None})]


def test_platforms_with_the_python_flavour_is_a_clear_error(tmp_path, capsys):
    assert main(["build", "--fmus", "python", "--fmi", "3", "--out", str(tmp_path)]) == 2
    assert "--fmus python builds none" in capsys.readouterr().err
