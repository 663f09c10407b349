"""The road-player and input-delay cores reproduce the master's road and delay buffer."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.delay import DelayBuffer
from cosim.roads import BumpRoad, SampledRoad
from fmu_common.delay_line import DelayConfigurationError, DelayLine
from fmu_delay.compensation import compensated_delay
from fmu_road.road_profile import (
    RoadConfigurationError,
    RoadPlayerParameters,
    RoadProfile,
    read_time_table,
)

H = 0.001


def test_bump_heights_and_slopes_are_the_masters_bit_for_bit():
    road = BumpRoad()
    player = RoadProfile(RoadPlayerParameters(step_size=H))
    t = np.arange(1001) * H
    z = road.height(t)  # what cosim.engine.master evaluates
    samples = np.array([player.sample(k) for k in range(1000)])
    np.testing.assert_array_equal(samples[:, 0], z[:-1])
    np.testing.assert_array_equal(samples[:, 1], (z[1:] - z[:-1]) / H)


def test_table_road_returns_its_samples_at_the_communication_points(tmp_path):
    t = np.arange(502) * H
    z = np.sin(7.0 * t) * 0.01
    path = tmp_path / "road.csv"
    rows = "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, z))
    path.write_text("time [s],height [m]\n" + rows)
    player = RoadProfile(RoadPlayerParameters(road="table", table="road.csv", step_size=H),
                         resources=tmp_path)
    master = SampledRoad(t, z).height(t)
    samples = np.array([player.sample(k) for k in range(500)])
    np.testing.assert_array_equal(samples[:, 0], master[:-2])
    np.testing.assert_array_equal(samples[:, 1], (master[1:-1] - master[:-2]) / H)
    assert player.sample(10_000) == (z[-1], 0.0)  # past the end: the last height, held


def test_road_parameters_are_checked_together():
    with pytest.raises(RoadConfigurationError) as info:
        RoadProfile(RoadPlayerParameters(road="cobbles", step_size=-1.0))
    assert len(info.value.problems) == 2 and "cobbles" in str(info.value)
    with pytest.raises(RoadConfigurationError, match="table"):
        RoadProfile(RoadPlayerParameters(road="table"))


def test_bad_table_is_refused_with_the_line(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("time [s],height [m]\n0,0\n0.001,x\n")
    with pytest.raises(RoadConfigurationError, match=":3:"):
        read_time_table(path)


def test_the_master_and_the_delay_fmu_share_one_delay_line():
    assert issubclass(DelayBuffer, DelayLine)


@pytest.mark.parametrize("tau", [0.003, 0.0405])
def test_initial_value_fills_the_history(tau):
    line = DelayLine(tau, H, initial_value=7.0)
    n = int(tau / H + 1e-9)  # whole steps of delay: that many outputs are the history
    out = [line.push(1.0) for _ in range(n + 5)]
    assert out[:n] == [7.0] * n
    assert out[-1] == 1.0


@pytest.mark.parametrize("tau", [H, 0.04, 0.0405])
def test_compensated_line_behind_one_step_realises_tau(tau):
    """Output after the step from t_k (pushed u_k), read at t_k+1, is U(t_k+1 - tau):
    the master's buffer at k+1."""
    rng = np.random.default_rng(2)
    u = rng.normal(size=300)
    line = DelayLine(compensated_delay(tau, H, 1), H)
    buffer = DelayBuffer(tau, H)
    reference = [buffer.push(v) for v in u]
    after_steps = [line.push(v) for v in u]
    np.testing.assert_allclose(after_steps[:-1], reference[1:], rtol=0, atol=1e-15)


def test_impulse_through_the_compensated_line_arrives_tau_after_it_was_sent():
    tau, k_imp = 0.04, 100
    line = DelayLine(compensated_delay(tau, H, 1), H)
    u = np.zeros(300)
    u[k_imp] = 1.0
    out = np.zeros(301)  # out[k] = output at t_k (after the step ending there)
    for k, v in enumerate(u):
        out[k + 1] = line.push(v)
    assert np.flatnonzero(out).tolist() == [k_imp + round(tau / H)]


def test_a_delay_shorter_than_the_coupling_step_is_refused():
    with pytest.raises(DelayConfigurationError, match="shorter than the 1 communication"):
        compensated_delay(0.0005, H, 1)
    assert compensated_delay(0.0005, H, 0) == 0.0005
    with pytest.raises(DelayConfigurationError, match=">= 0"):
        compensated_delay(-1.0, H, 1)
