"""The master for N controllers (cosim.engine.wired_master) through its wiring table
(cosim.engine.wiring): the quarter car is its N = 1 case (the plain loop's rows); the full
vehicle runs with four controllers, each with its own delay, symmetric left and right on
equal roads."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.controllers import make_controller
from cosim.engine.experiment import ControllerFMU, Experiment, ForceCommand
from cosim.engine.outputs import csv_file
from cosim.engine.plain_loop import run_plain
from cosim.engine.wired_master import run_wired
from cosim.engine.wiring import (
    ControllerWiring,
    Corner,
    RoadWiring,
    WiringTable,
    quarter_car_table,
    vehicle_table,
)
from cosim.errors import ConfigurationError
from cosim.roads import FlatRoad, make_road
from cosim.roads.vehicle import CORNERS, make_vehicle_road
from fmu_controller.parameters import ControllerParameters

pytestmark = pytest.mark.integration

#: The vehicle's defaults (fmu_vehicle/README.md): wheelbase a + b, tracks.
WHEELBASE, TRACK = 2.8, 1.6
STEP = 1e-3


@pytest.mark.parametrize("law, delay", [("ft", 0.0), ("ft", 0.0405), ("passive", 0.04)])
def test_the_quarter_car_as_its_n1_case_gives_the_plain_loops_rows(fmus, law, delay):
    """N = 1 with the Python FMUs: the rows of the cores in a plain Python loop
    (cosim.engine.plain_loop), to the round-off of the FMI layer."""
    experiment = Experiment(road=make_road("rough-lane"), stop_time=0.3, delay=delay)
    controller = make_controller(law, fmus, delay)
    table = quarter_car_table(fmus["QuarterCarPlant"], experiment.road, delay, controller)
    wired = run_wired(table, experiment)
    plain = run_plain(experiment, ControllerParameters(tau_nominal=delay)
                      if law == "ft" else None)
    assert wired.success and len(wired.time) == 301, wired.message
    for name in ("body_displacement", "body_acceleration", "tire_force", "actuator_force",
                 "actuator_force_delayed", "actuator_force_delayed_rate"):
        np.testing.assert_allclose(wired[name], plain[name], rtol=1e-13, atol=1e-12,
                                   err_msg=name)


def _vehicle(vehicle_fmu, road, corners, stop_time=1.5, **kwargs):
    return run_wired(vehicle_table(vehicle_fmu, road, corners),
                     Experiment(road=road, stop_time=stop_time, step=STEP), **kwargs)


def _road(spec="bump", speed=10.0, **kwargs):
    return make_vehicle_road(spec, speed, wheelbase=WHEELBASE, track_front=TRACK,
                             track_rear=TRACK, step=STEP, duration=1.5, **kwargs)


def _mirror(result, left, right):
    """The columns of the corner ``left`` that differ from those of ``right``."""
    return [n for n in result.signals if n.endswith(f"_{left}") and not np.array_equal(
        result[n], result[n[:-len(left)] + right], equal_nan=True)]


@pytest.mark.parametrize("law", ["ft", "passive"])
def test_the_vehicle_with_four_controllers_is_stable_and_symmetric(vehicle_fmu, native_fmus,
                                                                    law, tmp_path):
    """The bump across the road, the initial heave of 0.06 m: every left column equals its
    right column bit for bit, the roll stays exactly 0, the motion decays (its last 0.3 s
    below half the peak)."""
    controller = make_controller(law, native_fmus, 0.04)
    corners = {c: Corner(controller, 0.04, diagnostics=("S",) if law == "ft" else None)
               for c in CORNERS}
    road = _road()
    result = _vehicle(vehicle_fmu, road, corners, outputs=csv_file(tmp_path / "result.csv"))
    assert result.success and not result.diverged, result.message
    assert len(result.time) == 1501
    assert _mirror(result, "fl", "fr") == [] and _mirror(result, "rl", "rr") == []
    assert not np.any(result["roll"]) and not np.any(result["roll_rate"])
    heave = np.abs(result["heave"])
    assert heave[0] == 0.06 and heave[-300:].max() < 0.5 * heave.max()
    force = result["actuator_force_fl"]
    assert (np.any(force) if law == "ft" else not np.any(force))
    header = (tmp_path / "result.csv").read_text().splitlines()[0]
    for name in ("time", "heave", "pitch", "roll", "body_displacement_rr",
                 "road_height_rl", "actuator_force_delayed_fr"):
        assert f'"{name}"' in header


def test_each_corner_may_have_its_own_law_and_delay(vehicle_fmu, native_fmus):
    """fl ft at 40 ms, fr emod at 20 ms, rl ft at 33.5 ms, rr passive at 0 ms: each
    delayed force is its own command the corner's delay later (whole steps exactly, the
    fractional one by interpolation), and the corners differ."""
    delays = {"fl": 0.04, "fr": 0.02, "rl": 0.0335, "rr": 0.0}
    laws = {"fl": "ft", "fr": "emod", "rl": "ft", "rr": "passive"}
    corners = {c: Corner(make_controller(laws[c], native_fmus, delays[c]), delays[c])
               for c in CORNERS}
    result = _vehicle(vehicle_fmu, _road(), corners, stop_time=1.0)
    assert result.success, result.message
    for c in ("fl", "fr"):
        n = round(delays[c] / STEP)
        u, delayed = result[f"actuator_force_{c}"], result[f"actuator_force_delayed_{c}"]
        np.testing.assert_array_equal(delayed[n:], u[:-n], err_msg=c)
        assert not np.any(delayed[:n])
    u, delayed = result["actuator_force_rl"], result["actuator_force_delayed_rl"]
    np.testing.assert_allclose(delayed[34:], 0.5 * u[1:-33] + 0.5 * u[:-34], rtol=1e-14,
                               atol=1e-9)
    assert not np.any(result["actuator_force_rr"])
    assert result.metadata["delays"] == delays
    assert _mirror(result, "fl", "fr") != []
    assert np.abs(result["roll"]).max() > 0  # unequal corners roll the body


def test_the_table_refuses_an_input_driven_twice_and_names_both_problems():
    rows = tuple(ControllerWiring(name="a", controller=None, delay=0.0,
                                  force_input="actuator_force", rate_input=rate)
                 for rate in ("actuator_force_rate", "road_velocity"))
    table = WiringTable(plant="plant.fmu", controllers=rows,
                        roads=(RoadWiring("road_height", "road_velocity", FlatRoad()),))
    problems = table.problems()
    assert any("'a' appears 2 times" in p for p in problems)
    assert any("'actuator_force' is driven 2 times" in p for p in problems)
    assert any("'road_velocity' is driven 2 times" in p for p in problems)
    with pytest.raises(ConfigurationError, match="appears 2 times"):
        run_wired(table, Experiment(road=FlatRoad(), stop_time=0.1))


def test_wiring_names_the_fmus_lack_are_refused_before_the_run(fmus):
    """A plant input left unwired, a sensor the plant lacks, a controller input unfed."""
    controller = ControllerFMU(fmus["SuspensionController"], {})
    row = ControllerWiring(name="c", controller=controller, delay=0.0,
                           force_input="actuator_force", rate_input="actuator_force_rate",
                           sensors=(("body_displacement", "body_displacement"),
                                    ("body_jerk", "body_velocity")))
    table = WiringTable(plant=fmus["QuarterCarPlant"], controllers=(row,),
                        roads=(RoadWiring("road_height", "road_height_typo", FlatRoad()),))
    with pytest.raises(ConfigurationError) as error:
        run_wired(table, Experiment(road=FlatRoad(), stop_time=0.1))
    message = str(error.value)
    for part in ("no input 'road_height_typo'", "'road_velocity' of QuarterCarPlant.fmu is "
                 "wired to nothing", "'body_acceleration' is fed by no sensor",
                 "no output 'body_jerk'"):
        assert part in message


def test_an_open_loop_command_per_row_and_a_divergence_stop(fmus):
    """An open-loop row's command reaches the plant 13 steps later (tau = 13 h), sample
    for sample; a run beyond the divergence limit stops at the first row beyond it."""
    experiment = Experiment(road=make_road("bump"), stop_time=0.5, delay=0.013,
                            divergence_limit=0.08)
    force = ForceCommand(lambda t: 2000.0 * np.sin(40.0 * t), name="sine")
    result = run_wired(quarter_car_table(fmus["QuarterCarPlant"], experiment.road, 0.013,
                                         force), experiment)
    assert result.diverged and result.diverged_time == result.time[-1]
    beyond = np.maximum(np.abs(result["body_displacement"]),
                        np.abs(result["suspension_stroke"])) > 0.08
    assert beyond[-1] and not beyond[:-1].any()
    np.testing.assert_array_equal(result["actuator_force"], 2000.0 * np.sin(40.0 * result.time))
    delayed = result["actuator_force_delayed"][:-1]  # the last row: no step follows
    np.testing.assert_array_equal(delayed[13:], result["actuator_force"][:len(delayed) - 13])
    np.testing.assert_array_equal(delayed[:13], 0.0)


def test_run_vehicle_by_names_writes_the_vehicles_columns(vehicle_fmu, native_fmus,
                                                          tmp_path):
    """The bump under the left wheels only rolls the body, left side up first; the CSV
    holds every column of the result, the rear road the front's a wheelbase later."""
    from cosim.engine.vehicle_run import run_vehicle

    fmus = {**native_fmus, "VehicleRidePlant": vehicle_fmu}
    csv = tmp_path / "vehicle.csv"
    result = run_vehicle(fmus, "bump", controller={"fl": "ft", "fr": "ft", "rl": "passive",
                                                   "rr": "passive"},
                         delay=0.04, bump_side="left", speed=14.0, stop_time=0.6,
                         plant_parameters={"heave_0": 0.0}, csv=csv)
    assert result.success, result.message
    header = csv.read_text().splitlines()[0].replace('"', "").split(",")
    assert header == ["time", *result.signals]
    assert "S_fl" in header and "S_rl" not in header and "W_hat[1]_fl" not in header
    n = round(WHEELBASE / 14.0 / STEP)  # 200 steps
    np.testing.assert_array_equal(result["road_height_rl"][n:], result["road_height_fl"][:-n])
    assert not np.any(result["road_height_fr"])
    first = np.flatnonzero(result["roll"])[0]
    assert result["roll"][first] > 0
    # The metrics, streamed from the rows as they were recorded, are those of the rows.
    from cosim.metrics.vehicle import vehicle_metrics

    assert result.metrics == vehicle_metrics(result)
    assert result.metrics["body"]["roll_peak"] == np.max(np.abs(result["roll"])) > 0
    assert result.metrics["body"]["roll_acceleration_we_rms"] > 0
    with pytest.raises(ConfigurationError, match="exactly the corners"):
        run_vehicle(fmus, controller={"fl": "ft"})
