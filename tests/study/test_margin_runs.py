"""The quarter car's delay margin through the native FMUs, bounded: two delays around the
margin an independent continuous-time implementation of the loop puts near 49 ms
(decay rate -0.18 1/s at 47.5 ms, +0.09 1/s at 50 ms, issue 23)."""

from __future__ import annotations

import json
import shutil

import pytest

from cosim.cli.main import main
from cosim.study.margin_runs import MarginSettings

pytestmark = pytest.mark.integration


def _margin_run(fmus, tmp_path, fmi: str) -> dict:
    """``cosim delay-margin`` of ft at 47.5 and 50 ms through the native FMUs of FMI ``fmi``."""
    prebuilt = tmp_path / f"prebuilt{fmi}"
    folder = prebuilt / ("native" if fmi == "2" else "native-fmi3")
    folder.mkdir(parents=True)
    for name in ("QuarterCarPlant", "SuspensionController"):
        shutil.copy(fmus[name], folder)
    out = tmp_path / f"margin{fmi}"
    status = main(["delay-margin", "--controller", "ft", "--grid", "0.0475,0.05",
                   "--tolerance", "0.01", "--fmu-dir", str(prebuilt), "--fmus", "native",
                   "--fmi", fmi, "--workers", "1", "--out", str(out)])
    assert status == 0
    lines = (out / "delay_margin.csv").read_text().splitlines()
    assert lines[0].startswith("controller,delay_ms,decay_rate") and len(lines) == 3
    return json.loads((out / "delay_margin.json").read_text())["margins"]["ft"]


def test_the_paper_controller_margin_lies_between_the_independent_rates(native_fmus, tmp_path,
                                                                         capsys):
    ft = _margin_run(native_fmus, tmp_path, "2")
    rates = {d: r for d, r, _ in ft["grid_rates"]}
    assert rates[47.5] < 0 < rates[50.0]  # the signs of the independent implementation
    assert 47.5 < ft["margin_ms"] < 50.0 and ft["bracket_ms"] == [47.5, 50.0]
    assert "ft: delay margin" in capsys.readouterr().out


def test_the_fmi3_variants_give_the_fmi2_margin(native_fmus, native3_fmus, tmp_path):
    """``--fmi 3`` runs the FMI 3.0 FMUs (their files are the only ones in the FMI 3.0
    folder, so a run of the FMI 2.0 ones would fail); the same C core behind both wrappers
    gives the same rates, to round-off."""
    ft2, ft3 = _margin_run(native_fmus, tmp_path, "2"), _margin_run(native3_fmus, tmp_path, "3")
    for (d2, r2, _), (d3, r3, _) in zip(ft2["grid_rates"], ft3["grid_rates"], strict=True):
        assert d2 == d3 and r3 == pytest.approx(r2, rel=1e-12, abs=1e-15)
    assert ft3["margin_ms"] == pytest.approx(ft2["margin_ms"], rel=1e-12)


def test_settings_that_cannot_give_a_margin_are_refused_before_any_fmu(tmp_path, capsys):
    problems = MarginSettings(x1_0=0.0, stop_time=1.0).problems(["passive", "ft"])
    text = " ".join(problems)
    assert "x1(0)" in text and "before the stop time" in text and "passive" in text
    assert main(["delay-margin", "--grid", "0:0.1:-1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--grid: '0:0.1:-1' is neither" in err and len(err.strip().splitlines()) == 1
    assert main(["delay-margin", "--set", "Gamm=80", "--controller", "ft",
                 "--out", str(tmp_path / "o")]) == 2
    assert "Gamm" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_plant_parameters_reach_every_run_and_the_record(native_fmus, tmp_path):
    """``--plant-set m_s=900``: a heavier body than the controller's nominal model; its run
    at 20 ms is :func:`cosim.engine.point.run_point` of the same point, the rate the same."""
    from cosim.engine.point import RunPoint, run_point
    from cosim.study.delay_margin import FreeResponse, response_rate

    prebuilt = tmp_path / "prebuilt" / "native"
    prebuilt.mkdir(parents=True)
    for name in ("QuarterCarPlant", "SuspensionController"):
        shutil.copy(native_fmus[name], prebuilt)
    out = tmp_path / "margin"
    assert main(["delay-margin", "--controller", "ft", "--grid", "0.02,0.1",
                 "--tolerance", "0.1", "--plant-set", "m_s=900", "--fmu-dir",
                 str(prebuilt.parent), "--fmus", "native", "--workers", "1",
                 "--out", str(out)]) == 0
    content = json.loads((out / "delay_margin.json").read_text())
    assert content["settings"]["plant_parameters"] == {"m_s": 900.0}
    assert content["settings"]["x1_0"] == MarginSettings.x1_0
    point = RunPoint(road="flat", controller="ft", delay=0.02, stop_time=10.0, step=0.001,
                     plant_parameters=(("m_s", 900.0), ("x1_0", MarginSettings.x1_0)))
    fmus = {n: prebuilt / f"{n}.fmu" for n in ("QuarterCarPlant", "SuspensionController")}
    result = run_point(point, fmus, controller_outputs=[])
    assert result.signals["body_displacement"][0] == MarginSettings.x1_0
    response = FreeResponse(result.time, {s: result.signals[s] for s in MarginSettings.signals},
                            bool(result.diverged))
    rates = {d: r for d, r, _ in content["margins"]["ft"]["grid_rates"]}
    assert rates[20.0] == response_rate(response, MarginSettings.window)[0]
    default = MarginSettings().point("ft", 0.02)
    assert dict(default.plant_parameters) == {"x1_0": MarginSettings.x1_0}


def test_a_plant_parameter_that_is_not_the_plants_or_is_the_release_is_refused(tmp_path,
                                                                              capsys):
    for item, named in (("x1_0=0.05", "x1_0 is the release"), ("m_z=900", "m_z"),
                        ("m_s=-1", "m_s")):
        assert main(["delay-margin", "--controller", "ft", "--plant-set", item,
                     "--out", str(tmp_path / "o")]) == 2
        assert named in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
