"""``cosim tune`` without FMUs: the search spaces, the checks of a setup, the runs of a
setting, how its records become objectives and constraints, the Pareto front, and the
``cosim run`` command of a trial."""

from __future__ import annotations

import math
import shlex
import sys

import pytest
from support.paths import REPO

from cosim.cli.main import build_parser
from cosim.cli.run import _point, _resolve
from cosim.cli.run_options import OPTION_DEFAULTS
from cosim.interop.ssp import read_ssv
from cosim.metrics.accumulator import GROWTH_RATE_LIMIT
from cosim.tuning.evaluate import DELAY_FACTORS, UNSTABLE_VIOLATION, Limits, Scenario, evaluate
from cosim.tuning.search import TuningSetup, pareto_front
from cosim.tuning.space import SEARCH_SPACES, objective_problems, search_space


def _metrics(**changes):
    """Metrics of a well-behaved run (values chosen for the checks below)."""
    base = {"body_acceleration_wk_rms": 0.6, "body_displacement_rms": 0.01,
            "tire_load_ratio_peak": 0.5, "suspension_stroke_peak": 0.03,
            "actuator_force_peak": 800.0, "suspension_stroke_growth_rate": -0.1,
            "stable": True, "diverged": False, "success": True}
    return {**base, **changes}


def _records(*metrics, errors=("", "", "")):
    return [{"metrics": m, "error": e} for m, e in zip(metrics, errors)]


@pytest.mark.parametrize("controller", list(SEARCH_SPACES))
def test_every_range_brackets_the_default_and_every_end_is_a_valid_run(controller):
    for gain in SEARCH_SPACES[controller]:
        assert 0 < gain.low < gain.default < gain.high, gain
    assert TuningSetup(controller=controller).problems() == []


def test_the_ft_range_reaches_passive_like_softness():
    # U ~ -m_s (k_s + 1) x2 + ...: at the low end of k_s the sky-hook-like damping is below
    # the passive damper (b_s = 2500 N.s/m); the sky-hook baseline's 4648 lies inside.
    k_s = {g.name: g for g in SEARCH_SPACES["ft"]}["k_s"]
    assert 600.0 * (k_s.low + 1) < 2500.0 < 4647.6 < 600.0 * (k_s.high + 1)
    sky = SEARCH_SPACES["skyhook"][0]
    assert sky.low < 0.02 * sky.default


def test_a_fixed_gain_is_not_searched():
    names = [g.name for g in search_space("ft", {"Gamma": 80.0, "L": 0.06})]
    assert names == ["K", "Lambda", "k_s", "ell", "kappa"]


def test_objectives_must_be_numeric_metrics_named_once():
    assert objective_problems(["body_acceleration_wk_rms", "vdv"]) == []
    problems = objective_problems(["stable", "nosuch", "vdv", "vdv"])
    assert len(problems) == 3
    assert "'stable' is not a numeric metric" in problems[0]
    assert "'nosuch' is not a numeric metric" in problems[1]
    assert "vdv are given more than once" in problems[2]


def test_every_problem_of_a_setup_is_listed():
    setup = TuningSetup(objectives=("nosuch",), batch=1,
                        scenario=Scenario(road="nowhere", controller_settings=(("Gama", 3.0),)))
    text = " ".join(setup.problems())
    assert "'nosuch' is not a numeric metric" in text
    assert "The batch (NSGA-II population) must be >= 2, got 1." in text
    assert "Unknown road 'nowhere'" in text or "nowhere" in text
    assert "Gama is not a parameter of the controller ft" in text and "Gamma" in text
    fixed = TuningSetup(controller="skyhook", scenario=Scenario(
        controller_settings=(("c_sky", 1000.0),)))
    assert "is fixed by a setting: nothing to search" in " ".join(fixed.problems())
    assert "can be tuned are ft, skyhook, lqr" in TuningSetup(controller="passive").problems()[0]


def test_the_runs_of_a_setting_hold_the_nominal_delay_of_the_controller():
    scenario = Scenario(controller_settings=(("Gamma", 80.0),))
    points = scenario.points("ft", {"K": 2.0})
    assert [p.delay for p in points] == [0.04, 0.03, 0.05]
    assert dict(points[0].parameters) == {"Gamma": 80.0, "K": 2.0}  # follows the delay
    for p in points[1:]:
        assert dict(p.parameters) == {"Gamma": 80.0, "K": 2.0, "tau_nominal": 0.04}
    assert all(dict(p.plant_parameters) == {"x1_0": 0.0} for p in points)
    assert all((p.road, p.speed, p.stop_time, p.seed) == ("iso8608-C", 20.0, 10.0, 0)
               for p in points)
    reference = scenario.points("lqr", {}, settings=False)
    assert dict(reference[1].parameters) == {"tau_nominal": 0.04}
    assert scenario.point("passive", {}, 1.25).parameters == ()


def test_a_well_behaved_setting_is_feasible():
    ev = evaluate(_records(_metrics(), _metrics(), _metrics()), Limits())
    assert ev.feasible and ev.violated == [] and ev.error == ""
    assert ev.violations["pr2"] == pytest.approx(-0.5)
    assert ev.violations["force"] == pytest.approx(800.0 - 3000.0)
    assert ev.violations["stable_1.25"] == pytest.approx(-0.1 - GROWTH_RATE_LIMIT)
    assert ev.constraints["stable_0.75"] is True
    assert ev.value("body_acceleration_wk_rms") == 0.6


def test_each_constraint_makes_a_setting_infeasible():
    ok = _metrics()
    at_the_limit = evaluate(_records(_metrics(tire_load_ratio_peak=1.0), ok, ok), Limits())
    assert at_the_limit.violated == ["pr2"]  # PR2 is strict: ratio < 1
    assert at_the_limit.violations["pr2"] > 0
    stroke = evaluate(_records(_metrics(suspension_stroke_peak=0.2), ok, ok), Limits())
    assert stroke.violated == ["pr3"]
    force = evaluate(_records(_metrics(actuator_force_peak=3000.5), ok, ok), Limits())
    assert force.violated == ["force"]
    assert evaluate(_records(_metrics(actuator_force_peak=3000.0), ok, ok), Limits()).feasible
    growing = _metrics(suspension_stroke_growth_rate=0.5, stable=False)
    slow = evaluate(_records(ok, growing, ok), Limits())
    assert slow.violated == ["stable_0.75"]
    assert slow.violations["stable_0.75"] == pytest.approx(0.5 - GROWTH_RATE_LIMIT)
    diverged = _metrics(suspension_stroke_growth_rate=math.nan, stable=False, diverged=True)
    fast = evaluate(_records(ok, ok, diverged), Limits())
    assert fast.violated == ["stable_1.25"]
    assert fast.violations["stable_1.25"] == UNSTABLE_VIOLATION  # ranked behind a slow one
    assert fast.constraints["growth_rate_1.25"] != fast.constraints["growth_rate_1.25"]  # NaN


def test_a_failed_run_makes_the_setting_infeasible_with_its_reason():
    ev = evaluate(_records(_metrics(), {}, _metrics(),
                           errors=("", "FMU 'controller' failed at t = 0.2 s: non-finite", "")),
                  Limits())
    assert not ev.feasible
    assert ev.violated == ["stable_0.75"]
    assert ev.error == "at 0.75 x the delay: FMU 'controller' failed at t = 0.2 s: non-finite"
    missing = evaluate([None, None, None], Limits())
    assert not missing.feasible and math.isnan(missing.value("body_displacement_rms"))
    assert DELAY_FACTORS[0] == 1.0  # the first record is the nominal run


def test_the_pareto_front_of_hand_made_points():
    points = {"a": (1.0, 5.0), "b": (2.0, 2.0), "c": (2.0, 3.0), "d": (5.0, 1.0),
              "e": (3.0, 3.0), "f": (1.0, 5.0), "g": (math.nan, 0.0)}
    front = pareto_front(list(points), points.get)
    # c is dominated by b, e by b; a and f are equal (both kept); g has no value.
    assert front == ["a", "b", "d", "f"]


def test_the_run_command_of_a_trial_is_the_same_run(monkeypatch):
    scenario = Scenario(road="iso8608-D", speed=15.0, stop_time=4.0, road_seed=3,
                        delay=0.03, controller_settings=(("Gamma", 80),),
                        plant_settings=(("x1_0", 0.0), ("k_t", 190000.0)))
    gains = {"K": 0.1 + 0.2, "k_s": 7.123456789012345}
    command = scenario.run_command("ft", gains)
    argv = shlex.split(command)
    assert argv[:2] == ["cosim", "run"]
    monkeypatch.setattr(sys, "argv", argv)
    args = build_parser("run").parse_args(argv[1:])
    values, _ = _resolve(args)
    point, _, problems = _point(args, values)
    assert problems == [] and set(values) == set(OPTION_DEFAULTS)
    assert point == scenario.point("ft", gains)
    assert dict(point.parameters)["K"] == 0.30000000000000004  # the float itself


def test_the_shipped_tuned_gains_are_a_valid_ft_setting_inside_the_search_space():
    values = read_ssv(REPO / "examples" / "ft_tuned.ssv")
    space = {g.name: g for g in SEARCH_SPACES["ft"]}
    assert set(values) == set(space)
    assert all(space[k].low <= v <= space[k].high for k, v in values.items())
    assert Scenario().point("ft", values).problems() == []
