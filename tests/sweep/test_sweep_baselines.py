"""Sweeps over the baselines: FMU parameters checked per controller, the LQR weights
accepted as design settings, the FMUs each sweep needs, a sweep run on Dask."""

from __future__ import annotations

import pytest

from cosim.sweep.checks import required_fmus, validate
from cosim.sweep.execute import run_sweep
from cosim.sweep.spec import SweepSpecError, spec_from_dict


def test_a_sweep_ships_the_fmus_of_its_controllers():
    assert required_fmus(spec_from_dict({"run": {"delay": 0.0}})) == (
        "QuarterCarPlant", "SuspensionController")
    assert required_fmus(spec_from_dict({"grid": {"controller": ["passive", "lqr"]}})) == (
        "QuarterCarPlant", "BaselineController")
    assert required_fmus(spec_from_dict({"zip": {"controller": ["ft", "skyhook"]}})) == (
        "QuarterCarPlant", "SuspensionController", "BaselineController")


def test_parameters_are_checked_against_the_fmu_of_every_controller():
    """Before any FMU is built: every key must be a parameter (or, for the LQR, a weight of
    its design) of the FMU of every controller of the sweep but passive."""
    validate(spec_from_dict({"grid": {"controller": ["lqr", "lqr-nopredict", "passive"]},
                             "run": {"lqr_q_stroke": 100.0, "U_max": 2000.0}}))
    mixed = spec_from_dict({"grid": {"controller": ["ft", "skyhook", "lqr"]},
                            "run": {"Gamma": 80.0, "c_sky": 3000.0, "lqr_r_force": "x"}})
    with pytest.raises(SweepSpecError) as info:
        validate(mixed)
    problems = info.value.problems
    text = "\n".join(problems)
    assert "Gamma is not a parameter of the controller skyhook, lqr (BaselineController)" in text
    assert "c_sky is not a parameter of the controller ft (SuspensionController)" in text
    assert "lqr_r_force is not a parameter of the controller ft (SuspensionController)" in text
    assert "lqr_r_force is not a parameter of the controller skyhook (BaselineController)" \
        in text
    assert "lqr_r_force is a weight of the LQR design, a number; 'x' is not." in text
    assert len(problems) == 5, text


@pytest.mark.integration
def test_a_sweep_over_the_baselines_runs_on_dask(fmus):
    spec = spec_from_dict({"run": {"stop_time": 0.5, "road": "iso8608-C"},
                           "grid": {"controller": ["passive", "skyhook", "lqr",
                                                   "lqr-nopredict"]}})
    result = run_sweep(spec, fmus, workers=1, progress=False)
    assert [r["error"] for r in result.records] == [""] * 4
    aw = [r["metrics"]["body_acceleration_wk_rms"] for r in result.records]
    assert len(set(aw)) == 4 and all(a > 0 for a in aw)
