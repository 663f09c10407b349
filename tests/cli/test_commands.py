"""The subcommands that write artefacts, through ``cosim.cli.main.main`` in this process."""

from __future__ import annotations

import pytest

from cosim.cli import crosscheck as crosscheck_command
from cosim.cli.main import main
from cosim.interop.ssp import read_parameter_sets

pytestmark = pytest.mark.integration


def test_crosscheck_command(tmp_path, monkeypatch, capsys):
    calls = []

    def fake_write(out):
        calls.append(out)
        return {"QuarterCarPlant": tmp_path / "QuarterCarPlant"}

    monkeypatch.setattr(crosscheck_command, "write_crosscheck", fake_write)
    assert main(["crosscheck", "--out", str(tmp_path)]) == 0
    assert calls == [str(tmp_path)]
    assert f"QuarterCarPlant: {tmp_path / 'QuarterCarPlant'}" in capsys.readouterr().out


def test_export_ssp_command(tmp_path, fmus):
    out = tmp_path / "cli.ssp"
    fmu_dir = fmus["QuarterCarPlant"].parent
    assert main(["export-ssp", "--out", str(out), "--stop-time", "0.5", "--set", "Gamma=70",
                 "--plant-set", "x1_0=0.02", "--fmu-dir", str(fmu_dir)]) == 0
    params = read_parameter_sets(out)
    assert params["controller"]["Gamma"] == 70.0
    assert params["plant"]["x1_0"] == 0.02
    assert out.stat().st_size > 0


def test_export_ssp_lists_and_checks_its_controllers(capsys):
    with pytest.raises(SystemExit) as info:
        main(["export-ssp", "--controller", "passive"])
    assert info.value.code == 2
    assert "invalid choice: 'passive'" in capsys.readouterr().err
