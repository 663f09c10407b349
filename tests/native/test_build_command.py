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
