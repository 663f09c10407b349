"""Tests of cosim.roads.crg on the shipped Belgian-block OpenCRG file."""


import numpy as np
import pytest
from support.paths import REPO

from cosim.roads.crg import read_crg_profile

BELGIAN_BLOCK = REPO / "road_data" / "belgian_block.crg"

# road_data/README.md: 10 m long (u = 730 ... 740 m, 0.01 m increments),
# v = -1.7 ... 1.7 m; along v = 0 std about 2.6 cm, range about -6.6 ... +3.9 cm.
# The README rounds to 1 mm, so the tolerance is half a millimetre
# (measured: std 2.617 cm, min -6.551 cm, max +3.924 cm).
README_STD = 0.026
README_MIN = -0.066
README_MAX = 0.039
README_LENGTH = 10.0
README_INCREMENT = 0.01
STAT_ATOL = 0.0005  # m


def test_belgian_block_matches_readme_statistics():
    x, z = read_crg_profile(BELGIAN_BLOCK)
    assert x[0] == 0.0
    assert x[-1] == pytest.approx(README_LENGTH)
    np.testing.assert_allclose(np.diff(x), README_INCREMENT, rtol=1e-9)
    assert x.size == 1001
    assert np.std(z) == pytest.approx(README_STD, abs=STAT_ATOL)
    assert z.min() == pytest.approx(README_MIN, abs=STAT_ATOL)
    assert z.max() == pytest.approx(README_MAX, abs=STAT_ATOL)


def test_lateral_offset_and_spacing():
    x_edge, z_edge = read_crg_profile(BELGIAN_BLOCK, lateral_offset=1.7)
    _, z_centre = read_crg_profile(BELGIAN_BLOCK, lateral_offset=0.0)
    assert not np.allclose(z_edge, z_centre)
    x_fine, z_fine = read_crg_profile(BELGIAN_BLOCK, spacing=0.005)
    assert x_fine.size == 2001
    # the grid points of the fine profile equal the default profile
    np.testing.assert_allclose(z_fine[::2], z_centre, atol=1e-12)


@pytest.mark.parametrize("offset", [-1.71, 1.8, 5.0])
def test_lateral_offset_outside_v_range_raises(offset):
    with pytest.raises(ValueError, match=r"v range -1\.7 \.\.\. 1\.7 m of .*belgian_block\.crg"):
        read_crg_profile(BELGIAN_BLOCK, lateral_offset=offset)


def test_bad_spacing_raises():
    with pytest.raises(ValueError, match="spacing must be a positive finite number"):
        read_crg_profile(BELGIAN_BLOCK, spacing=0.0)


def test_missing_file_raises(tmp_path):
    missing = tmp_path / "missing.crg"
    with pytest.raises(FileNotFoundError, match="missing.crg"):
        read_crg_profile(missing)


def test_text_file_is_not_crg(tmp_path):
    text_file = tmp_path / "not_a_road.crg"
    text_file.write_text("this is a plain text file\nnot an OpenCRG road\n")
    with pytest.raises(ValueError, match="not_a_road.crg.*not a readable ASAM OpenCRG file"):
        read_crg_profile(text_file)
