r"""ISO 2631-1:1997 ride comfort: frequency weighting :math:`W_k`, :math:`a_w`, VDV.

The weighting :math:`W_k` (vertical, z axis, seated, standing or recumbent
person) is the product of four analog transfer functions in the Laplace
variable :math:`s = j 2\pi f` (ISO 2631-1:1997, Annex A; the same parameters
are tabulated in ISO 8041):

band limiting, a second-order Butterworth high-pass and low-pass
(:math:`Q_1 = Q_2 = 1/\sqrt{2}`),

.. math::

    H_h(s) = \frac{s^2}{s^2 + \omega_1 s / Q_1 + \omega_1^2}, \qquad
    H_l(s) = \frac{\omega_2^2}{s^2 + \omega_2 s / Q_2 + \omega_2^2},

the acceleration-velocity transition (proportional to acceleration below
:math:`f_3`, to velocity above :math:`f_4`),

.. math::

    H_t(s) = \frac{1 + s/\omega_3}{1 + s/(Q_4 \omega_4) + s^2/\omega_4^2},

and the upward step (gain :math:`(\omega_5/\omega_6)^2` at low frequency,
1 at high frequency),

.. math::

    H_s(s) = \frac{1 + s/(Q_5 \omega_5) + s^2/\omega_5^2}
                  {1 + s/(Q_6 \omega_6) + s^2/\omega_6^2}
             \left(\frac{\omega_5}{\omega_6}\right)^2,

with :math:`\omega_i = 2\pi f_i`, so that

.. math::

    W_k(s) = H_h(s)\, H_l(s)\, H_t(s)\, H_s(s).

From the weighted acceleration :math:`a_w(t)` over a duration :math:`T`, the
standard's basic evaluation is the weighted RMS acceleration (clause 6.1,
m/s\ :sup:`2`) and, for signals with shocks, the fourth-power vibration dose
value (clause 6.3.2, m/s\ :sup:`1.75`):

.. math::

    a_w = \left(\frac{1}{T}\int_0^T a_w^2(t)\,dt\right)^{1/2}, \qquad
    \mathrm{VDV} = \left(\int_0^T a_w^4(t)\,dt\right)^{1/4}.

Discretisation. Each of the four sections is discretised on its own with the
bilinear (Tustin) transform, prewarped at the section's characteristic
frequency :math:`f_c`:

.. math::

    s \leftarrow K_c \frac{z - 1}{z + 1}, \qquad
    K_c = \frac{\omega_c}{\tan(\omega_c / (2 f_s))}.

The bilinear transform maps the whole analog frequency axis onto the digital
one (no aliasing, stable sections stay stable); prewarping makes the digital
response exact at :math:`f_c`, where each section's response changes fastest.
The :math:`f_c` are :math:`f_1` (high-pass), :math:`f_2` (low-pass),
:math:`f_4` (transition) and :math:`\sqrt{f_5 f_6}` (upward step). At
:math:`f_s = 1000` Hz the digital :math:`|W_k|` is within 0.03 % of the
analog one up to 16 Hz, 0.25 % at 31.5 Hz, 1.4 % at 80 Hz and 3.3 % at
100 Hz (plain bilinear without prewarping: 0.07 %, 0.34 %, 3.4 %, 6 %); the
tests check 16 Hz and 31.5 Hz. The error grows as :math:`(f/f_s)^2`, so a
lower :math:`f_s` is coarser (0.9 % at 31.5 Hz for 500 Hz). The sections run
as cascaded second-order sections (``scipy.signal.sosfilt``) from rest, so the
output starts with a transient of the 0.4 Hz high-pass (time constant about
0.6 s): discard a few seconds before computing :math:`a_w` of a stationary
signal.
"""

from __future__ import annotations

import functools
import logging
import math

import numpy as np
from scipy import signal

logger = logging.getLogger(__name__)

__all__ = [
    "F1",
    "F2",
    "F3",
    "F4",
    "F5",
    "F6",
    "Q1",
    "Q2",
    "Q4",
    "Q5",
    "Q6",
    "vdv",
    "weighted_rms",
    "wk_filter",
    "wk_frequency_response",
    "wk_sos",
]

# ISO 2631-1:1997, Table A.1 (and ISO 8041, table of weighting parameters),
# weighting W_k. Frequencies in Hz, quality factors dimensionless.
#: Band-limiting high-pass corner frequency f1, Hz.
F1 = 0.4
#: Band-limiting low-pass corner frequency f2, Hz.
F2 = 100.0
#: Quality factor of the band-limiting high-pass (second-order Butterworth).
Q1 = 1.0 / math.sqrt(2.0)
#: Quality factor of the band-limiting low-pass (second-order Butterworth).
Q2 = 1.0 / math.sqrt(2.0)
#: Acceleration-velocity transition: zero frequency f3, Hz.
F3 = 12.5
#: Acceleration-velocity transition: pole frequency f4, Hz.
F4 = 12.5
#: Acceleration-velocity transition: quality factor Q4.
Q4 = 0.63
#: Upward step: zero frequency f5, Hz.
F5 = 2.37
#: Upward step: quality factor Q5 of the zeros.
Q5 = 0.91
#: Upward step: pole frequency f6, Hz.
F6 = 3.35
#: Upward step: quality factor Q6 of the poles.
Q6 = 0.91

#: Prewarping frequencies of the four sections, Hz (see the module docstring).
_PREWARP_HIGH_PASS = F1
_PREWARP_LOW_PASS = F2
_PREWARP_TRANSITION = F4
_PREWARP_UPWARD_STEP = math.sqrt(F5 * F6)

_TWO_PI = 2.0 * math.pi


def _analog_sections() -> list[tuple[np.ndarray, np.ndarray, float]]:
    """The four analog sections as (b, a, prewarp frequency in Hz), descending powers of s."""
    w1, w2, w3, w4, w5, w6 = (_TWO_PI * f for f in (F1, F2, F3, F4, F5, F6))
    high_pass = (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / Q1, w1**2]), _PREWARP_HIGH_PASS)
    low_pass = (np.array([0.0, 0.0, w2**2]), np.array([1.0, w2 / Q2, w2**2]), _PREWARP_LOW_PASS)
    transition = (
        np.array([0.0, 1.0 / w3, 1.0]),
        np.array([1.0 / w4**2, 1.0 / (Q4 * w4), 1.0]),
        _PREWARP_TRANSITION,
    )
    step_gain = (w5 / w6) ** 2
    upward_step = (
        step_gain * np.array([1.0 / w5**2, 1.0 / (Q5 * w5), 1.0]),
        np.array([1.0 / w6**2, 1.0 / (Q6 * w6), 1.0]),
        _PREWARP_UPWARD_STEP,
    )
    return [high_pass, low_pass, transition, upward_step]


def wk_frequency_response(f) -> np.ndarray:
    r"""Analog frequency response :math:`W_k(j 2\pi f)` of ISO 2631-1.

    .. math::

        W_k(s) = H_h(s)\, H_l(s)\, H_t(s)\, H_s(s), \qquad s = j 2 \pi f

    (see the module docstring for the four factors).

    Parameters
    ----------
    f : array_like
        Frequencies in Hz (non-negative, finite).

    Returns
    -------
    numpy.ndarray
        Complex response (dimensionless; acceleration in, weighted
        acceleration out) with the shape of ``f``. ``abs()`` of it is the
        weighting factor the standard tabulates (there multiplied by 1000).

    Raises
    ------
    ValueError
        If a frequency is negative or not finite.
    """
    f_array = np.asarray(f, dtype=float)
    if not np.all(np.isfinite(f_array)) or np.any(f_array < 0.0):
        raise ValueError(
            "The frequencies must be non-negative and finite (Hz), but at least one is not: "
            f"minimum {np.nanmin(f_array)!r}, maximum {np.nanmax(f_array)!r}."
        )
    s = 1j * _TWO_PI * f_array
    response = np.ones_like(s)
    for b, a, _ in _analog_sections():
        response = response * np.polyval(b, s) / np.polyval(a, s)
    return response


def _check_fs(fs) -> float:
    """Validate a sampling frequency and return it as float."""
    if not (isinstance(fs, (int, float, np.integer, np.floating)) and math.isfinite(fs) and fs > 0):
        raise ValueError("The sampling frequency fs must be a positive finite number (Hz), "
                         f"but it is {fs!r}.")
    fs = float(fs)
    if fs <= 2.0 * F2:
        raise ValueError(
            f"The sampling frequency fs must exceed twice the band-limiting frequency f2 = {F2} Hz "
            f"of W_k, that is {2.0 * F2} Hz, but it is {fs!r} Hz."
        )
    return fs


def wk_sos(fs: float) -> np.ndarray:
    r"""Digital :math:`W_k` as second-order sections for sampling frequency ``fs``.

    Each analog section is discretised by the bilinear transform prewarped
    at its characteristic frequency :math:`f_c`,
    :math:`s \leftarrow K_c (z-1)/(z+1)`,
    :math:`K_c = \omega_c / \tan(\omega_c / (2 f_s))`.

    Parameters
    ----------
    fs : float
        Sampling frequency in Hz; must exceed :math:`2 f_2 = 200` Hz.

    Returns
    -------
    numpy.ndarray
        Array of shape (4, 6) in the ``scipy.signal.sosfilt`` format.

    Raises
    ------
    ValueError
        If ``fs`` is not a finite number above 200 Hz.
    """
    return _wk_sos(_check_fs(fs)).copy()


@functools.lru_cache(maxsize=16)
def _wk_sos(fs: float) -> np.ndarray:
    """:func:`wk_sos` once per sampling frequency (each run of a sweep asks again)."""
    rows = []
    for b, a, f_c in _analog_sections():
        w_c = _TWO_PI * f_c
        k_c = w_c / math.tan(w_c / (2.0 * fs))
        # scipy's bilinear substitutes s = 2 fs' (z-1)/(z+1); fs' = K_c/2 prewarps at f_c.
        b_z, a_z = signal.bilinear(b, a, fs=k_c / 2.0)
        b_z = np.pad(b_z, (3 - b_z.size, 0))
        a_z = np.pad(a_z, (3 - a_z.size, 0))
        rows.append(np.concatenate([b_z / a_z[0], a_z / a_z[0]]))
    return np.array(rows)


def _as_signal(a) -> np.ndarray:
    """Validate an acceleration signal: 1-D, finite, at least one sample."""
    a_array = np.asarray(a, dtype=float)
    if a_array.ndim != 1 or a_array.size == 0:
        raise ValueError(
            f"The acceleration must be a non-empty 1-D array, but its shape is {a_array.shape}."
        )
    if not np.all(np.isfinite(a_array)):
        raise ValueError(
            f"The acceleration must be finite, but {int(np.count_nonzero(~np.isfinite(a_array)))} "
            f"of its {a_array.size} samples are not."
        )
    return a_array


def wk_filter(a, fs: float) -> np.ndarray:
    """Apply the digital ISO 2631-1 weighting :math:`W_k` to an acceleration.

    Parameters
    ----------
    a : array_like
        Vertical acceleration in m/s\\ :sup:`2`, sampled uniformly at ``fs``.
    fs : float
        Sampling frequency in Hz; must exceed 200 Hz (twice :math:`f_2`).

    Returns
    -------
    numpy.ndarray
        Weighted acceleration :math:`a_w(t)` in m/s\\ :sup:`2`, same length.
        The filter starts from rest (zero initial state).

    Raises
    ------
    ValueError
        If ``a`` is not a finite, non-empty 1-D array or ``fs`` is invalid.
    """
    a_array = _as_signal(a)
    return signal.sosfilt(wk_sos(fs), a_array)


def _discard(a_w: np.ndarray, fs: float, discard_time: float) -> np.ndarray:
    """Drop the first ``discard_time`` seconds of a weighted signal."""
    if not (isinstance(discard_time, (int, float, np.integer, np.floating))
            and math.isfinite(discard_time) and discard_time >= 0):
        raise ValueError("discard_time must be a non-negative finite number (s), "
                         f"but it is {discard_time!r}.")
    n_discard = int(round(discard_time * fs))
    if n_discard >= a_w.size:
        raise ValueError(
            f"discard_time = {discard_time!r} s drops all {a_w.size} samples "
            f"({a_w.size / fs!r} s at fs = {fs!r} Hz); it must be shorter than the signal."
        )
    return a_w[n_discard:]


def weighted_rms(a, fs: float, *, discard_time: float = 0.0) -> float:
    r"""Frequency-weighted RMS acceleration :math:`a_w` (ISO 2631-1, 6.1).

    .. math::

        a_w = \left(\frac{1}{T}\int_0^T a_w^2(t)\,dt\right)^{1/2}
            \approx \left(\frac{1}{N}\sum_{k=0}^{N-1} a_w[k]^2\right)^{1/2}

    Parameters
    ----------
    a : array_like
        Vertical acceleration in m/s\ :sup:`2`, sampled at ``fs``.
    fs : float
        Sampling frequency in Hz; must exceed 200 Hz.
    discard_time : float, optional, keyword-only
        Seconds at the start of the weighted signal left out of the mean, to
        drop the filter's start-up transient; 0 by default.

    Returns
    -------
    float
        :math:`a_w` in m/s\ :sup:`2`.

    Raises
    ------
    ValueError
        For an invalid signal, ``fs`` or ``discard_time``.
    """
    fs_value = _check_fs(fs)
    a_w = _discard(wk_filter(a, fs_value), fs_value, discard_time)
    return float(np.sqrt(np.mean(a_w**2)))


def vdv(a, fs: float) -> float:
    r"""Vibration dose value (ISO 2631-1, 6.3.2) of a vertical acceleration.

    .. math::

        \mathrm{VDV} = \left(\int_0^T a_w^4(t)\,dt\right)^{1/4}
            \approx \left(\frac{1}{f_s}\sum_{k=0}^{N-1} a_w[k]^4\right)^{1/4}

    Parameters
    ----------
    a : array_like
        Vertical acceleration in m/s\ :sup:`2`, sampled at ``fs``.
    fs : float
        Sampling frequency in Hz; must exceed 200 Hz.

    Returns
    -------
    float
        VDV in m/s\ :sup:`1.75`, over the whole signal (the dose is
        cumulative, so nothing is discarded).

    Raises
    ------
    ValueError
        For an invalid signal or ``fs``.
    """
    fs_value = _check_fs(fs)
    a_w = wk_filter(a, fs_value)
    return float((np.sum(a_w**4) / fs_value) ** 0.25)
