"""Road profiles and CSV validation (checklist 24, 26)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from cosim.roads import BumpRoad, SampledRoad, make_road, read_csv_profile


def test_bump_follows_the_formula_of_sun_gao_kaynak():
    road = BumpRoad(amplitude=0.1, length=5.0, speed=12.5)
    t = np.array([-0.1, 0.0, 0.1, 0.2, 0.4, 0.5])
    expected = [0.0, 0.0, 0.05 * (1 - np.cos(2 * np.pi * 12.5 * 0.1 / 5)), 0.1, 0.0, 0.0]
    np.testing.assert_allclose(road.height(t), expected, atol=1e-15)


def test_distance_profile_is_driven_at_the_speed(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("distance [m],height [mm]\n0,0\n10,20\n20,0\n")
    road = read_csv_profile(path, speed=5.0)
    np.testing.assert_allclose(road.height(np.array([0.0, 1.0, 2.0, 3.0, 4.0])),
                               [0.0, 0.01, 0.02, 0.01, 0.0])
    assert road.end_time == pytest.approx(4.0)


def test_time_profile(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text('"time [s]","height [m]"\n0,0\n1,0.5\n')
    road = make_road(str(path))
    np.testing.assert_allclose(road.height(np.array([0.5])), [0.25])


@pytest.mark.parametrize("content,fragment", [
    ("", "empty"),
    ("time,height\n0,0\n1,1\n", "no unit"),
    ("time [s],height [m]\n0,0\n", "at least two"),
    ("time [s],height [m]\n0,0\n1,nan\n", ":3: non-finite"),
    ("time [s],height [m]\n0,0\n1,1\n1,2\n", ":4:"),
    ("time [s],height [m]\n0,0\nabc,1\n", ":3: not a number"),
    ("speed [m/s],height [m]\n0,0\n1,1\n", "unknown first column"),
    ("time [s],slope [m]\n0,0\n1,1\n", "unknown second column"),
    ("time [h],height [m]\n0,0\n1,1\n", "unknown time unit"),
    ("time [s],height [m],x [m]\n0,0,0\n1,1,1\n", "two columns"),
])
def test_malformed_csv_is_refused_with_the_file_and_line(tmp_path, content, fragment):
    path = tmp_path / "road.csv"
    path.write_text(content)
    with pytest.raises(ConfigurationError) as info:
        read_csv_profile(path)
    assert fragment in str(info.value)


def test_unknown_road_name():
    with pytest.raises(ConfigurationError, match="Unknown road 'cobbles'"):
        make_road("cobbles")


def test_profile_shorter_than_the_run_is_an_error_unless_held():
    road = SampledRoad([0.0, 1.0], [0.0, 0.1], kind="time")
    with pytest.raises(ConfigurationError, match="ends at t = 1 s"):
        road.check_covers(0.0, 2.0)
    road.check_covers(0.0, 2.0, past_end="hold")
    np.testing.assert_allclose(road.height(np.array([1.5, 3.0])), [0.1, 0.1])


def test_a_too_short_time_profile_is_not_told_to_lower_the_speed(tmp_path):
    """The speed does not stretch a profile given in time: the advice is what helps."""
    path = tmp_path / "short.csv"
    path.write_text("time [s],height [m]\n0,0\n2.5,0.01\n")
    road = make_road(str(path), speed=20.0)
    with pytest.raises(ConfigurationError) as info:
        road.check_covers(0.0, 10.0)
    message = str(info.value)
    assert "speed" not in message.replace("the speed does not change", "")
    assert "--speed" not in message
    assert "at most 2.5 s (--stop-time)" in message and "--road-past-end hold" in message
    road.check_covers(0.0, 2.5)  # what the message advises is enough
    road.check_covers(0.0, 10.0, past_end="hold")


def test_a_too_short_distance_profile_is_told_the_speed_that_fits(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("distance [m],height [m]\n0,0\n50,0.01\n")
    with pytest.raises(ConfigurationError) as info:
        make_road(str(path), speed=20.0).check_covers(0.0, 10.0)
    message = str(info.value)
    # 50 m at 20 m/s last 2.5 s; driven for 10 s the speed must be at most 5 m/s.
    assert "50 m long" in message and "at most 2.5 s (--stop-time)" in message
    assert "lower the speed to at most 5 m/s (--speed)" in message
    make_road(str(path), speed=5.0).check_covers(0.0, 10.0)  # the advised speed fits


def test_the_label_of_a_road_driven_at_a_speed_says_the_speed(tmp_path):
    time_profile = tmp_path / "t.csv"
    time_profile.write_text("time [s],height [m]\n0,0\n2.5,0.01\n")
    assert make_road("iso8608-C", 20.0, seed=1).label == "ISO 8608 class C (seed 1) at 20 m/s"
    assert make_road("rough-lane", 12.5, duration=1.0).label == "rough-lane at 12.5 m/s"
    assert make_road("belgian-block", 8.0).label.endswith("(v = 0 m) at 8 m/s")
    assert make_road("bump", 5.0).label.count("5 m/s") == 1  # the bump's name has V
    assert make_road("flat", 20.0).label == "flat"
    assert make_road(str(time_profile), 20.0).label == "t.csv"  # the speed does nothing


def test_profile_must_start_at_or_before_the_run():
    road = SampledRoad([0.5, 1.0], [0.0, 0.1], kind="time")
    with pytest.raises(ConfigurationError, match="starts at t = 0.5 s"):
        road.check_covers(0.0, 1.0)


@pytest.mark.parametrize("name", ["flat", "bump", "bumpy-random", "rough-lane", "iso8608-A",
                                  "iso8608-H", "belgian-block"])
def test_every_named_road_is_available(name):
    road = make_road(name, speed=2.0, duration=4.0)
    z = road.height(np.linspace(0.0, 4.0, 401))
    assert np.all(np.isfinite(z))
    road.check_covers(0.0, 4.0)


def test_random_road_seed_is_reproducible_and_length_follows_the_run():
    a = make_road("iso8608-C", speed=20.0, duration=30.0, seed=3)
    b = make_road("iso8608-C", speed=20.0, duration=30.0, seed=3)
    c = make_road("iso8608-C", speed=20.0, duration=30.0, seed=4)
    t = np.linspace(0, 30, 3001)
    assert np.array_equal(a.height(t), b.height(t))
    assert not np.array_equal(a.height(t), c.height(t))
    a.check_covers(0.0, 30.0)


def test_crg_file_with_lateral_offset_and_bad_offset():
    from cosim.roads import shipped_road_file

    path = str(shipped_road_file("belgian_block.crg"))
    centre = make_road(path, speed=2.0)
    side = make_road(path, speed=2.0, lateral_offset=0.5)
    t = np.linspace(0, 4, 50)
    assert not np.array_equal(centre.height(t), side.height(t))
    with pytest.raises(ConfigurationError, match="belgian_block"):
        make_road(path, speed=2.0, lateral_offset=3.0)
