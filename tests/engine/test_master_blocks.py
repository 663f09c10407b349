"""The master steps a block of communication points at a time (cosim.engine.wired_master): the
result must not depend on where the blocks end, and a run that stops inside a later block
must end exactly where a check at every step would end it."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.experiment import ControllerFMU, Experiment, ForceCommand
from cosim.engine.master import run
from cosim.engine.plain_loop import run_plain
from cosim.engine.wired_master import BLOCK_ROWS
from cosim.errors import ConfigurationError
from cosim.roads import BumpRoad, make_road
from fmu_controller.parameters import ControllerParameters

pytestmark = pytest.mark.integration

PARAMS = {"law": "ft", "tau_nominal": 0.04, "Gamma": 80.0, "L": 0.06}


def _same(a, b):
    assert list(a.signals) == list(b.signals)
    np.testing.assert_array_equal(a.time, b.time)
    for name in a.signals:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("rows", [1, 7, 250])
def test_the_result_does_not_depend_on_the_block_length(plant_fmu, controller_fmu,
                                                         rows):
    experiment = Experiment(road=make_road("rough-lane"), stop_time=0.6)
    controller = ControllerFMU(controller_fmu, PARAMS)
    reference = run(plant_fmu, experiment, controller=controller)
    blocked = run(plant_fmu, experiment, controller=controller, block_rows=rows)
    assert reference.success and blocked.success
    _same(reference, blocked)
    assert reference.metrics.keys() == blocked.metrics.keys()
    for key, value in reference.metrics.items():  # sums taken block by block: round-off
        if isinstance(value, float):
            np.testing.assert_allclose(value, blocked.metrics[key], rtol=1e-12, err_msg=key)
        else:
            assert value == blocked.metrics[key], key


def test_a_run_over_several_blocks_equals_the_plain_loop(plant_fmu, controller_fmu):
    """10 001 rows: more than one block of the default length."""
    experiment = Experiment(road=make_road("rough-lane"), stop_time=10.0)
    assert experiment.n_steps + 1 > BLOCK_ROWS
    fmu = run(plant_fmu, experiment, controller=ControllerFMU(controller_fmu, PARAMS),
              controller_outputs=["S"])
    plain = run_plain(experiment, ControllerParameters(**PARAMS))
    assert fmu.success, fmu.message
    assert len(fmu.time) == experiment.n_steps + 1
    for name in ("body_displacement", "body_acceleration", "tire_force", "actuator_force",
                 "actuator_force_delayed"):
        np.testing.assert_allclose(fmu[name], plain[name], rtol=1e-13, atol=1e-12, err_msg=name)
    assert np.isnan(fmu["S"][-1]) and np.isfinite(fmu["S"][:-1]).all()


def test_an_open_loop_command_is_applied_tau_later_across_blocks(plant_fmu):
    experiment = Experiment(road=BumpRoad(), stop_time=0.5, delay=0.013)
    force = ForceCommand(lambda t: 100.0 * np.sin(40.0 * t), name="sine")
    result = run(plant_fmu, experiment, controller=force, block_rows=64)
    assert result.success
    t = result.time
    np.testing.assert_array_equal(result["actuator_force"], 100.0 * np.sin(40.0 * t))
    delayed = np.where(t >= 0.013 - 1e-12, 100.0 * np.sin(40.0 * (t - 0.013)), 0.0)
    np.testing.assert_allclose(result["actuator_force_delayed"], delayed, rtol=0, atol=1e-9)


@pytest.mark.parametrize("mode,rows", [(1, 1901), (3, 1902)])
def test_a_fault_in_a_later_block_keeps_every_row_before_it(faulty_plant_fmu, mode, rows):
    """Fault at t = 1.9 s with blocks of 500 points: the fourth block. Discard (mode 1)
    keeps the rows up to the failed step; NaN outputs (mode 3) end at the NaN row."""
    result = run(faulty_plant_fmu, Experiment(road=BumpRoad(), stop_time=3.0),
                 plant_parameters={"fault_time": 1.9, "fault_mode": mode}, block_rows=500)
    assert not result.success
    assert len(result.time) == rows
    assert result.time[-1] == pytest.approx((rows - 1) * 1e-3)
    assert np.isfinite(result["body_displacement"][:-1]).all()
    if mode == 3:
        assert result.diverged and result.diverged_time == pytest.approx(1.901)
        assert "non-finite value of body_displacement at t = 1.901 s" in result.message
        assert np.isnan(result["actuator_force_delayed"][-1])
    else:
        assert result.message.startswith("FMU 'plant' failed at t = 1.9 s")


def test_divergence_in_a_later_block_ends_the_result_at_the_first_point_beyond(plant_fmu):
    push = ForceCommand(lambda t: np.where(t > 1.0, 2e6, 0.0), name="push")
    result = run(plant_fmu, Experiment(road=BumpRoad(), stop_time=2.0, delay=0.0),
                 controller=push, block_rows=300)
    assert result.success and result.diverged
    x = np.maximum(np.abs(result["body_displacement"]), np.abs(result["suspension_stroke"]))
    assert (x[:-1] <= 1.0).all() and x[-1] > 1.0
    assert result.diverged_time == result.time[-1] > 1.0
    assert np.isnan(result["actuator_force_delayed"][-1])
    assert np.isnan(result["road_velocity"][-1])
    assert "diverged at t =" in result.message


def test_an_open_loop_function_must_give_one_value_per_time(plant_fmu):
    experiment = Experiment(road=BumpRoad(), stop_time=0.05)
    constant = run(plant_fmu, experiment, controller=ForceCommand(lambda t: 250.0))
    assert (constant["actuator_force"] == 250.0).all()
    with pytest.raises(ConfigurationError, match="one value per time.*shape \\(2,\\)"):
        run(plant_fmu, experiment, controller=ForceCommand(lambda t: np.zeros(2)))


def test_a_non_finite_command_is_named_alone(plant_fmu):
    """Plant outputs finite, command NaN from t = 0.1 s: the message names the command only."""
    nan_later = ForceCommand(lambda t: np.where(t > 0.1 - 1e-12, np.nan, 0.0), name="nan")
    result = run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.5), controller=nan_later)
    assert not result.success and result.diverged
    assert result.message == "non-finite value of actuator_force at t = 0.1 s"
    assert len(result.time) == 101
