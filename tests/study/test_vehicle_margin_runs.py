"""The full vehicle's delay margin (issue 23, item 7), bounded: the run callable of
``cosim delay-margin --vehicle full`` through native FMUs at two delays of the paper's
controller, one clearly stable and one where the vehicle's roll is known to diverge (ft at
every corner, tau = 40 ms: the roll peaks at 0.51 rad in 4 s on ISO C at 20 m/s, while the
quarter car's margin is 49 ms), and the refusals of settings that cannot give a margin."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from cosim.cli.main import main
from cosim.study.delay_margin import response_rate
from cosim.study.vehicle_margin_runs import VehicleMarginSettings

#: A delay well inside the vehicle's margin, and the one where its roll diverges.
STABLE_DELAY, ROLL_UNSTABLE_DELAY = 0.02, 0.04


@pytest.fixture(scope="module")
def vehicle_fmus(tmp_path_factory, native_vehicle_fmu, native_fmus):
    """A ``--fmu-dir``'s ``native/`` with the native plant and controller (the session's)."""
    out = tmp_path_factory.mktemp("vehicle_margin_fmus") / "native"
    out.mkdir()
    fmus = {"VehicleRidePlant": native_vehicle_fmu,
            "SuspensionController": native_fmus["SuspensionController"]}
    for name, path in fmus.items():
        (out / f"{name}.fmu").symlink_to(path)
    return {name: out / f"{name}.fmu" for name in fmus}


@pytest.mark.integration
def test_a_roll_only_instability_is_caught_and_a_stable_delay_passes(vehicle_fmus, tmp_path,
                                                                     capsys):
    out = tmp_path / "margin"
    status = main(["delay-margin", "--vehicle", "full", "--controller", "ft",
                   "--grid", f"{STABLE_DELAY},{ROLL_UNSTABLE_DELAY}", "--tolerance", "0.02",
                   "--fmu-dir", str(vehicle_fmus["VehicleRidePlant"].parent.parent),
                   "--fmus", "native", "--workers", "1", "--out", str(out)])
    assert status == 0 and "ft: delay margin" in capsys.readouterr().out
    content = json.loads((out / "delay_margin.json").read_text())
    assert content["settings"]["vehicle"] == "full"
    assert content["margins"]["ft"]["bracket_ms"] == [STABLE_DELAY * 1e3,
                                                      ROLL_UNSTABLE_DELAY * 1e3]
    stable, unstable = csv.DictReader((out / "delay_margin.csv").open())
    rate = {s: float(stable[f"{s}_rate"]) for s in ("heave", "pitch", "roll")}
    # no signal grows (heave and pitch decay below the fit's floor before its window: NaN)
    assert stable["diverged"] == "False" and float(stable["decay_rate"]) < 0
    assert rate["roll"] < 0 and not any(r >= 0 for r in rate.values())
    rate = {s: float(unstable[f"{s}_rate"]) for s in ("heave", "pitch", "roll")}
    # heave and pitch decay, the roll grows: the roll alone decides
    assert rate["heave"] < 0 and rate["pitch"] < 0 < rate["roll"]
    assert float(unstable["decay_rate"]) >= rate["roll"] and unstable["diverged"] == "True"


@pytest.mark.integration
def test_with_the_roll_inertia_that_decouples_the_sides_the_roll_decays_at_40_ms(
        vehicle_fmus, tmp_path):
    """``--plant-set r_roll=0.8``: the half track, so I_roll / (4 (t/2)^2) is the 600 kg of
    a corner and each side is the quarter car in roll, whose margin is 49 ms (an
    independent continuous-time implementation, tests/study/test_margin_runs.py): at the
    paper's 40 ms the roll that diverges with the default 0.6 m must decay."""
    out = tmp_path / "margin"
    assert main(["delay-margin", "--vehicle", "full", "--controller", "ft",
                 "--grid", f"{STABLE_DELAY},{ROLL_UNSTABLE_DELAY}", "--plant-set", "r_roll=0.8",
                 "--fmu-dir", str(vehicle_fmus["VehicleRidePlant"].parent.parent),
                 "--fmus", "native", "--workers", "1", "--out", str(out)]) == 0
    content = json.loads((out / "delay_margin.json").read_text())
    assert content["settings"]["plant_parameters"] == {"r_roll": 0.8}
    _, row = csv.DictReader((out / "delay_margin.csv").open())
    assert float(row["delay_ms"]) == ROLL_UNSTABLE_DELAY * 1e3
    assert row["diverged"] == "False" and float(row["roll_rate"]) < 0
    assert float(row["decay_rate"]) < 0


@pytest.mark.integration
def test_a_heave_only_release_would_call_the_roll_unstable_delay_stable(vehicle_fmus):
    # why the release displaces all three modes: the symmetric body on a flat road never
    # leaves roll = 0 when only heave is released
    heave_only = VehicleMarginSettings(heave_0=0.06, pitch_0=0.0, roll_0=0.0)
    assert any("heave, pitch and roll" in p for p in heave_only.problems(["ft"]))
    response = heave_only.run_callable("ft", vehicle_fmus)([ROLL_UNSTABLE_DELAY])[0]
    assert not np.any(response.signals["roll"]) and not response.diverged
    rate, fits = response_rate(response, heave_only.window)
    assert rate < 0 and math.isnan(fits["roll"].rate)


def test_settings_that_cannot_give_a_vehicle_margin_are_refused_before_any_fmu(tmp_path,
                                                                              capsys):
    problems = VehicleMarginSettings(roll_0=0.0, stop_time=1.0,
                                     plant_parameters=(("heave_0", 0.1), ("m_body", -1.0)))
    text = " ".join(problems.problems(["passive", "ft"]))
    assert "heave, pitch and roll" in text and "before the stop time" in text
    assert "passive" in text and "heave_0" in text
    text = " ".join(VehicleMarginSettings(plant_parameters=(("m_body", -1.0),),
                                          pitch_0=math.inf).problems(["ft"]))
    assert "m_body" in text and "finite" in text
    assert any("Gamm" in p for p in VehicleMarginSettings(
        parameters=(("ft", (("Gamm", 80.0),)),)).problems(["ft"]))
    for args in (["--vehicle", "full", "--x1-0", "0.05"], ["--roll-0", "0.02"],
                 ["--vehicle", "full", "--roll-0", "0"]):
        assert main(["delay-margin", *args, "--controller", "ft",
                     "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert ("release of --vehicle" in err or "heave, pitch and roll" in err), err
    assert not (tmp_path / "o").exists()
