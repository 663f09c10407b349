"""Tests of cosim.roads.paper: the stand-ins for the paper's two Carsim roads."""

import numpy as np
import pytest

from cosim.roads import iso8608
from cosim.roads import paper as paper_roads
from cosim.roads.paper import bumpy_random_road, cosine_bumps, rough_straight_lane

PAPER_SPEED = 12.5  # m/s
MIN_DURATION = 10.0  # s


@pytest.mark.parametrize("road", [bumpy_random_road, rough_straight_lane])
def test_defaults_last_ten_seconds_and_start_flat(road):
    x, z = road()
    assert x[0] == 0.0 and np.all(np.diff(x) > 0)
    assert x[-1] / PAPER_SPEED >= MIN_DURATION
    np.testing.assert_allclose(np.diff(x), iso8608.DEFAULT_SPACING, rtol=1e-9)
    assert z[0] == 0.0
    assert x.shape == z.shape and np.all(np.isfinite(z))


@pytest.mark.parametrize("road", [bumpy_random_road, rough_straight_lane])
def test_reproducible(road):
    np.testing.assert_array_equal(road()[1], road()[1])
    assert not np.allclose(road(seed=1)[1], road(seed=2)[1])


def test_bumpy_road_is_random_part_plus_bumps():
    x, z = bumpy_random_road()
    _, z_random = iso8608.synthesize_profile(paper_roads.BUMPY_ROAD_CLASS,
                                             paper_roads.PAPER_ROAD_LENGTH,
                                             paper_roads.BUMPY_SEED)
    bumps = z - z_random
    np.testing.assert_allclose(bumps, cosine_bumps(x), atol=1e-15)
    # five bumps on 150 m: at 25, 50, 75, 100, 125 m, each 5 cm high at its middle
    starts = np.flatnonzero(np.diff((bumps > 0).astype(int)) == 1)
    assert starts.size == 5
    middles = (paper_roads.BUMPY_FIRST_BUMP + paper_roads.BUMPY_BUMP_LENGTH / 2
               + 25.0 * np.arange(5))
    np.testing.assert_allclose(np.interp(middles, x, bumps), paper_roads.BUMPY_BUMP_HEIGHT,
                               rtol=1e-9)


def test_straight_lane_is_class_b():
    x, z = rough_straight_lane()
    _, expected = iso8608.synthesize_profile("B", paper_roads.PAPER_ROAD_LENGTH,
                                             paper_roads.STRAIGHT_LANE_SEED)
    np.testing.assert_array_equal(z, expected)


def test_cosine_bump_shape():
    x = np.linspace(0.0, 10.0, 1001)
    z = cosine_bumps(x, height=0.1, bump_length=4.0, bump_spacing=5.0, first_bump_at=1.0)
    # bumps at 1-5 m and 6-10 m; zero outside, peak 0.1 m in the middle
    assert np.all(z[x < 1.0] == 0.0) and np.all(z[(x > 5.0) & (x < 6.0)] == 0.0)
    assert z.max() == pytest.approx(0.1)
    assert np.interp(3.0, x, z) == pytest.approx(0.1)
    # a bump that would be cut by the end of the road is left out
    assert cosine_bumps(x, 0.1, 4.0, 5.0, 7.0).max() == 0.0


def test_bump_argument_errors():
    with pytest.raises(ValueError, match="bump length.*bump spacing"):
        cosine_bumps(np.arange(10.0), bump_length=-1.0, bump_spacing=-2.0)
