r"""Stand-ins for the two Carsim roads of the paper (its Fig. 4).

The paper drives its quarter car over "a) bumpy and random road condition" and
"b) straight lane with example road roughness", both made in Carsim; neither
profile is published. This module builds reproducible substitutes from
ISO 8608 random profiles (:mod:`cosim.roads.iso8608`):

* :func:`bumpy_random_road` -- an ISO 8608 class C profile plus a train of
  identical one-period cosine bumps,

  .. math::

      z(x) = z_{C}(x) + \sum_{k=0}^{N_b - 1} b(x - x_1 - k\,d_b), \qquad
      b(s) = \begin{cases}
          \frac{h_b}{2}\left(1 - \cos\frac{2\pi s}{L_b}\right), & 0 \le s \le L_b \\
          0, & \text{otherwise}
      \end{cases}

  with height :math:`h_b = 0.05` m, length :math:`L_b = 5` m, pitch
  :math:`d_b = 25` m and first bump at :math:`x_1 = 25` m; at 12.5 m/s a bump
  lasts 0.4 s (fundamental 2.5 Hz, near the body mode) and one comes every
  2 s. Each bump starts and ends with zero height and zero slope.

* :func:`rough_straight_lane` -- an ISO 8608 class B profile alone (a good
  road with "example roughness").

Both default to 150 m, 12 s at 12.5 m/s, with samples every 0.02 m (1.6 ms
at 12.5 m/s); see :data:`cosim.roads.iso8608.DEFAULT_SPACING` for why that spacing
resolves the content. The random part uses the ISO 8608 band 0.011 to 2.83
cycles/m and the 5 m half-cosine fade-in of
:func:`cosim.roads.iso8608.synthesize_profile`, so both roads start at
:math:`z = 0` with zero slope.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from cosim.roads import iso8608

logger = logging.getLogger(__name__)

__all__ = [
    "BUMPY_BUMP_HEIGHT",
    "BUMPY_BUMP_LENGTH",
    "BUMPY_BUMP_SPACING",
    "BUMPY_FIRST_BUMP",
    "BUMPY_ROAD_CLASS",
    "BUMPY_SEED",
    "PAPER_ROAD_LENGTH",
    "STRAIGHT_LANE_CLASS",
    "STRAIGHT_LANE_SEED",
    "bumpy_random_road",
    "cosine_bumps",
    "rough_straight_lane",
]

#: Default length of both roads, m: 12 s at the paper's 12.5 m/s (45 km/h).
PAPER_ROAD_LENGTH = 150.0

#: ISO 8608 class of the random part of the bumpy road ("average" road).
BUMPY_ROAD_CLASS = "C"
#: Default seed of the bumpy road's random part.
BUMPY_SEED = 8608
#: Bump height h_b, m. 5 cm is a common height of the one-period cosine bump
#: in active-suspension studies.
BUMPY_BUMP_HEIGHT = 0.05
#: Bump length L_b, m (0.4 s at 12.5 m/s, fundamental 2.5 Hz).
BUMPY_BUMP_LENGTH = 5.0
#: Distance d_b between the starts of successive bumps, m (2 s at 12.5 m/s).
BUMPY_BUMP_SPACING = 25.0
#: Start x_1 of the first bump, m (after the 5 m fade-in; 2 s at 12.5 m/s).
BUMPY_FIRST_BUMP = 25.0

#: ISO 8608 class of the straight lane ("good" road).
STRAIGHT_LANE_CLASS = "B"
#: Default seed of the straight lane.
STRAIGHT_LANE_SEED = 2631

#: Slack when deciding whether a bump still fits before the end of the road, m.
_FIT_TOLERANCE = 1e-9


def cosine_bumps(
    x,
    height: float = BUMPY_BUMP_HEIGHT,
    bump_length: float = BUMPY_BUMP_LENGTH,
    bump_spacing: float = BUMPY_BUMP_SPACING,
    first_bump_at: float = BUMPY_FIRST_BUMP,
) -> np.ndarray:
    r"""Height of a train of one-period cosine bumps.

    .. math::

        z_b(x) = \sum_{k \ge 0} b(x - x_1 - k\,d_b), \qquad
        b(s) = \frac{h_b}{2}\left(1 - \cos\frac{2\pi s}{L_b}\right)
        \text{ for } 0 \le s \le L_b,\ 0 \text{ otherwise}

    Only bumps that end within ``x`` (that is, :math:`x_1 + k d_b + L_b \le
    \max x`) are placed, so no bump is cut off at the end of the road.

    Parameters
    ----------
    x : array_like
        Distances in m, increasing.
    height : float, optional
        Bump height :math:`h_b` in m (0.05 m); may be negative for dips.
    bump_length : float, optional
        Bump length :math:`L_b` in m (5 m).
    bump_spacing : float, optional
        Distance :math:`d_b` between bump starts in m (25 m); at least
        ``bump_length`` so that bumps do not overlap.
    first_bump_at : float, optional
        Start :math:`x_1` of the first bump in m (25 m).

    Returns
    -------
    numpy.ndarray
        Bump heights in m with the shape of ``x``.

    Raises
    ------
    ValueError
        For a non-finite height, a non-positive length, a spacing shorter
        than the bump or a negative first position; the message lists every
        problem.
    """
    x = np.asarray(x, dtype=float)
    problems = []
    if not math.isfinite(height):
        problems.append(f"The bump height must be finite (m), but it is {height!r}.")
    if not (math.isfinite(bump_length) and bump_length > 0):
        problems.append("The bump length must be a positive finite number (m), but it is "
                        f"{bump_length!r}.")
    if not (math.isfinite(bump_spacing) and bump_spacing >= bump_length):
        problems.append(
            f"The bump spacing must be finite and at least the bump length {bump_length!r} m "
            f"so that bumps do not overlap, but it is {bump_spacing!r} m."
        )
    if not (math.isfinite(first_bump_at) and first_bump_at >= 0):
        problems.append("The first bump position must be a non-negative finite number (m), "
                        f"but it is {first_bump_at!r}.")
    if problems:
        raise ValueError("Invalid bump train: " + " ".join(problems))

    z = np.zeros_like(x)
    if x.size == 0:
        return z
    x_end = float(x.max())
    k = 0
    while True:
        start = first_bump_at + k * bump_spacing
        if start + bump_length > x_end + _FIT_TOLERANCE:
            break
        s = x - start
        inside = (s >= 0.0) & (s <= bump_length)
        z[inside] += 0.5 * height * (1.0 - np.cos(2.0 * np.pi * s[inside] / bump_length))
        k += 1
    return z


def bumpy_random_road(
    length: float = PAPER_ROAD_LENGTH,
    seed: int = BUMPY_SEED,
    road_class: str = BUMPY_ROAD_CLASS,
    bump_height: float = BUMPY_BUMP_HEIGHT,
    bump_length: float = BUMPY_BUMP_LENGTH,
    bump_spacing: float = BUMPY_BUMP_SPACING,
    first_bump_at: float = BUMPY_FIRST_BUMP,
    spacing: float = iso8608.DEFAULT_SPACING,
    bound: str = "mean",
) -> tuple[np.ndarray, np.ndarray]:
    r"""Stand-in for the paper's "bumpy and random road" (Fig. 4a).

    .. math::

        z(x) = z_{ISO}(x) + z_b(x)

    :math:`z_{ISO}` is :func:`cosim.roads.iso8608.synthesize_profile` of
    ``road_class`` (class C, geometric-mean roughness
    :math:`G_d(n_0) = 256 \cdot 10^{-6}` m\ :sup:`3`, band 0.011 to 2.83
    cycles/m, 1000 sinusoids, 5 m half-cosine fade-in, random phases from
    ``seed``); :math:`z_b` is :func:`cosine_bumps` (by default 5 cm high,
    5 m long, one every 25 m from 25 m on: five bumps on the 150 m road, at
    2, 4, 6, 8 and 10 s at 12.5 m/s).

    Parameters
    ----------
    length : float, optional
        Road length in m; 150 m (12 s at 12.5 m/s) by default.
    seed : int, optional
        Seed of the random part; 8608 by default.
    road_class : str, optional
        ISO 8608 class of the random part; ``"C"`` by default.
    bump_height, bump_length, bump_spacing, first_bump_at : float, optional
        Bump train, see :func:`cosine_bumps`; 0.05 m, 5 m, 25 m and 25 m.
    spacing : float, optional
        Sample spacing in m; 0.02 m by default.
    bound : {"lower", "mean", "upper"}, optional
        Which :math:`G_d(n_0)` of the class to use; the geometric mean.

    Returns
    -------
    x : numpy.ndarray
        Distances in m, ``x[k] = k * spacing``, from 0.
    z : numpy.ndarray
        Road height in m; ``z[0] = 0`` with zero slope.

    Raises
    ------
    ValueError
        For invalid arguments (see :func:`cosim.roads.iso8608.synthesize_profile`
        and :func:`cosine_bumps`).
    """
    x, z_random = iso8608.synthesize_profile(road_class, length, seed, spacing=spacing, bound=bound)
    z_bumps = cosine_bumps(x, bump_height, bump_length, bump_spacing, first_bump_at)
    logger.debug(
        "Bumpy random road: class %s, seed %r, %.6g m, %d bumps of %.4g m.",
        road_class,
        seed,
        x[-1],
        int(np.count_nonzero(np.diff((z_bumps != 0).astype(int)) == 1)),
        bump_height,
    )
    return x, z_random + z_bumps


def rough_straight_lane(
    length: float = PAPER_ROAD_LENGTH,
    seed: int = STRAIGHT_LANE_SEED,
    road_class: str = STRAIGHT_LANE_CLASS,
    spacing: float = iso8608.DEFAULT_SPACING,
    bound: str = "mean",
) -> tuple[np.ndarray, np.ndarray]:
    r"""Stand-in for the paper's "straight lane with example road roughness" (Fig. 4b).

    :func:`cosim.roads.iso8608.synthesize_profile` of ``road_class`` alone: class B
    by default (geometric-mean roughness :math:`G_d(n_0) = 64 \cdot 10^{-6}`
    m\ :sup:`3`, a quarter of class C's PSD, half its RMS), band 0.011 to
    2.83 cycles/m, 1000 sinusoids, 5 m half-cosine fade-in, random phases
    from ``seed``.

    Parameters
    ----------
    length : float, optional
        Road length in m; 150 m (12 s at 12.5 m/s) by default.
    seed : int, optional
        Seed of the profile; 2631 by default.
    road_class : str, optional
        ISO 8608 class; ``"B"`` by default.
    spacing : float, optional
        Sample spacing in m; 0.02 m by default.
    bound : {"lower", "mean", "upper"}, optional
        Which :math:`G_d(n_0)` of the class to use; the geometric mean.

    Returns
    -------
    x : numpy.ndarray
        Distances in m, ``x[k] = k * spacing``, from 0.
    z : numpy.ndarray
        Road height in m; ``z[0] = 0`` with zero slope.

    Raises
    ------
    ValueError
        For invalid arguments (see :func:`cosim.roads.iso8608.synthesize_profile`).
    """
    return iso8608.synthesize_profile(road_class, length, seed, spacing=spacing, bound=bound)
