r"""Measured road profiles from ASAM OpenCRG files.

An OpenCRG file stores a road surface as a regular grid of heights over a
reference line: :math:`u` runs along the reference line (m), :math:`v` across
it (m, positive to the left). :func:`read_crg_profile` evaluates the surface
along one long section :math:`v = v_0` through the ASAM OpenCRG C library (the
``pycrg`` bindings, ``pycrg.RoadSurface``), with the file's own modifiers
applied as OpenCRG applies them by default, and returns a distance-domain
profile

.. math::

    x_k = k\,\Delta x, \qquad z_k = z_{CRG}(u_{start} + x_k,\ v_0),
    \qquad k = 0, 1, \dots, \left\lfloor \frac{u_{end} - u_{start}}{\Delta x} \right\rfloor

where :math:`z_{CRG}` is OpenCRG's interpolation of the grid (linear in
:math:`u` and :math:`v`). Without a ``$ROAD_CRG_MODS`` section in the file,
OpenCRG's default modifiers move the start of the reference line to
:math:`x = y = z = 0`, so the profile along :math:`v = 0` starts at
:math:`z_0 = 0`; elsewhere :math:`z_0` is in general not zero. Nothing else is
done to the heights: no detrending, no removal of the mean (about -1.5 cm
along :math:`v = 0` of the Belgian block) and no fade-in.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["read_crg_profile"]

#: Slack when comparing a lateral offset or a sample count with the file's
#: ranges, in m: OpenCRG keeps some values in single precision.
_RANGE_TOLERANCE = 1e-9


def _import_pycrg():
    """Import pycrg, or explain how to get it."""
    try:
        import pycrg
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "Reading OpenCRG files needs the 'pycrg' package (bindings to the ASAM OpenCRG C API); "
            "install it with 'pip install pycrg'."
        ) from exc
    return pycrg


def _open_surface(path: Path):
    """Open a CRG file as a pycrg.RoadSurface, mapping failures to builtin exceptions."""
    if not path.exists():
        raise FileNotFoundError(f"The OpenCRG file {str(path)!r} does not exist.")
    if not path.is_file():
        raise ValueError(f"The OpenCRG path {str(path)!r} is not a regular file (it is a "
                         "directory or special file).")
    pycrg = _import_pycrg()
    try:
        return pycrg.RoadSurface.open(path)
    except pycrg.OpenCRGError as exc:
        raise ValueError(
            f"The file {str(path)!r} is not a readable ASAM OpenCRG file; OpenCRG reports: {exc}"
        ) from exc


def _check_spacing(spacing, u_length: float, path: Path) -> list[str]:
    problems = []
    if not (isinstance(spacing, (int, float, np.integer, np.floating)) and math.isfinite(spacing)
            and spacing > 0):
        problems.append(f"The spacing must be a positive finite number (m), but it is {spacing!r}.")
    elif spacing > u_length:
        problems.append(
            f"The spacing must not exceed the length {u_length!r} m of the road in {str(path)!r}, "
            f"but it is {spacing!r} m."
        )
    return problems


def read_crg_profile(
    path: str | os.PathLike[str],
    lateral_offset: float = 0.0,
    spacing: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Read the longitudinal profile of an OpenCRG road at a lateral position.

    .. math::

        x_k = k\,\Delta x, \qquad z_k = z_{CRG}(u_{start} + x_k,\ v_0)

    Parameters
    ----------
    path : str or os.PathLike
        The ``.crg`` file.
    lateral_offset : float, optional
        Lateral position :math:`v_0` of the long section in m (0 = reference
        line, positive to the left); must lie within the file's
        :math:`v` range.
    spacing : float, optional
        Sample spacing :math:`\Delta x` in m. ``None`` (default) uses the
        file's :math:`u` increment, so the samples fall on the measured grid
        and no interpolation happens along :math:`u` (for the Belgian block,
        0.01 m: 1.25 ms at 12.5 m/s). A finer spacing interpolates linearly
        between grid points and adds no content; a coarser one drops content.

    Returns
    -------
    x : numpy.ndarray
        Distance from the start of the reference line in m, :math:`x = u -
        u_{start}`, strictly increasing from 0.
    z : numpy.ndarray
        Road height in m, as OpenCRG evaluates it (after the file's
        modifiers, or OpenCRG's defaults).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file is not a readable OpenCRG file, ``lateral_offset`` lies
        outside the file's :math:`v` range, ``spacing`` is not positive or
        exceeds the road length, or the surface cannot be evaluated along the
        long section. Every message names the file.
    ImportError
        If ``pycrg`` is not installed.

    Notes
    -----
    OpenCRG itself extrapolates beyond the lateral borders of the data (its
    default border mode keeps the last value), so the range of
    ``lateral_offset`` is checked here instead of relying on OpenCRG.
    """
    path = Path(path)
    with _open_surface(path) as surface:
        u_start, u_end = surface.u_range()
        v_right, v_left = surface.v_range()
        u_increment, _ = surface.increments()
        u_length = u_end - u_start

        problems = []
        if not (isinstance(lateral_offset, (int, float, np.integer, np.floating))
                and math.isfinite(lateral_offset)):
            problems.append("The lateral offset must be a finite number (m), but it is "
                            f"{lateral_offset!r}.")
        elif not (v_right - _RANGE_TOLERANCE <= lateral_offset <= v_left + _RANGE_TOLERANCE):
            problems.append(
                f"The lateral offset must lie within the v range {v_right!r} ... {v_left!r} m "
                f"of {str(path)!r}, but it is {lateral_offset!r} m."
            )
        if spacing is None:
            spacing = u_increment
        problems.extend(_check_spacing(spacing, u_length, path))
        if problems:
            raise ValueError(" ".join(problems))

        n_samples = int(math.floor(u_length / spacing + _RANGE_TOLERANCE)) + 1
        x = float(spacing) * np.arange(n_samples, dtype=float)
        z = surface.uv_to_z_many(u_start + x, float(lateral_offset))

    n_invalid = int(np.count_nonzero(~np.isfinite(z)))
    if n_invalid:
        raise ValueError(
            f"OpenCRG could not evaluate {n_invalid} of the {n_samples} points of {str(path)!r} "
            f"along v = {lateral_offset!r} m; expected a height at every point."
        )
    logger.debug(
        "Read OpenCRG profile from %s at v = %.6g m: %d samples, spacing %.6g m, "
        "u %.6g ... %.6g m, "
        "z std %.4g m.",
        path,
        lateral_offset,
        n_samples,
        spacing,
        u_start,
        u_end,
        float(np.std(z)),
    )
    return x, np.asarray(z, dtype=float)
