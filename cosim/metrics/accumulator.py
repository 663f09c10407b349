r"""Comfort and safety metrics of a run: the paper's PR1-PR3 and ISO 2631-1.

Every metric is taken over the whole run, from the start time to the stop
time (or to where the run ended). Names, as written to ``metrics.json``:

=================================  ======  ==================================================
name                               unit    meaning
=================================  ======  ==================================================
``body_displacement_rms``          m       PR1 (4): RMS of x1
``body_displacement_peak``         m       PR1: max |x1|
``body_acceleration_rms``          m/s2    PR1: RMS of dx2/dt (unweighted)
``body_acceleration_peak``         m/s2    PR1: max |dx2/dt|
``body_acceleration_wk_rms``       m/s2    ISO 2631-1 frequency-weighted RMS a_w (W_k)
``vdv``                            m/s1.75 ISO 2631-1 vibration dose value of the W_k-weighted acceleration
``tire_load_ratio_peak``           1       PR2 (5): max |F_t + F_b| / ((m_s + m_u) g)
``tire_load_ratio_time_over_1``    1       PR2: fraction of samples with ratio >= 1
``pr2_satisfied``                  bool    ratio < 1 throughout
``suspension_stroke_peak``         m       PR3 (6): max |x1 - x3|
``suspension_stroke_limit``        m       z_max = 0.15 m (the paper's section IV)
``pr3_satisfied``                  bool    max |x1 - x3| < z_max
``actuator_force_rms``             N       RMS of the command U
``actuator_force_peak``            N       max |U|
``settling_time``                  s       time after which |x1| stays within 2 % of |x1(0)|
                                           (null if it never does within the run, or x1(0) = 0)
``diverged``, ``diverged_time``    –, s    the divergence guard stopped the run
=================================  ======  ==================================================

The ISO 2631-1 metrics need a sampling rate above 200 Hz (a step below
5 ms); for a coarser step they are null.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import sosfilt

from cosim.defaults import Z_MAX
from cosim.metrics import iso2631

__all__ = ["METRIC_NAMES", "METRIC_UNITS", "MetricsAccumulator", "Z_MAX", "compute_metrics",
           "metric_label", "settling_time"]
#: Settling band as a fraction of |x1(0)|.
SETTLING_FRACTION = 0.02
#: Lowest sampling rate [Hz] at which the W_k filter is evaluated.
MIN_WK_SAMPLING_RATE = 200.0


#: Every metric name compute_metrics and MetricsAccumulator.result return, in order.
METRIC_NAMES = (
    "body_displacement_rms", "body_displacement_peak", "body_acceleration_rms",
    "body_acceleration_peak", "body_acceleration_wk_rms", "vdv", "tire_load_ratio_peak",
    "tire_load_ratio_time_over_1", "suspension_stroke_peak", "suspension_stroke_limit",
    "actuator_force_rms", "actuator_force_peak", "settling_time", "pr2_satisfied",
    "pr3_satisfied", "diverged", "diverged_time", "success", "message", "end_time",
)

#: The unit of every numeric metric (the table of the module docstring; "1" = ratio).
METRIC_UNITS = {
    "body_displacement_rms": "m", "body_displacement_peak": "m",
    "body_acceleration_rms": "m/s2", "body_acceleration_peak": "m/s2",
    "body_acceleration_wk_rms": "m/s2", "vdv": "m/s1.75", "tire_load_ratio_peak": "1",
    "tire_load_ratio_time_over_1": "1", "suspension_stroke_peak": "m",
    "suspension_stroke_limit": "m", "actuator_force_rms": "N", "actuator_force_peak": "N",
    "settling_time": "s", "diverged_time": "s", "end_time": "s",
}


def metric_label(name: str) -> str:
    """An axis label of metric ``name``: the name with its unit, ``"vdv [m/s1.75]"``
    (a name without a known unit stays as it is)."""
    unit = METRIC_UNITS.get(name)
    return f"{name} [{unit}]" if unit else name


def _finite(x: np.ndarray) -> np.ndarray:
    return x[np.isfinite(x)]


def settling_time(time: np.ndarray, x: np.ndarray, fraction: float = SETTLING_FRACTION) -> float:
    """First time after which ``|x|`` stays within ``fraction * |x[0]|`` (NaN if never)."""
    acc = _Settling(fraction)
    acc.update(np.asarray(time, float), np.asarray(x, float))
    return acc.value()


class _Settling:
    """Streaming settling time: the sample after the last one outside the band."""

    def __init__(self, fraction: float):
        self.fraction = fraction
        self.band = None
        self.candidate = math.nan  # NaN while the last sample seen is outside the band

    def update(self, time: np.ndarray, x: np.ndarray) -> None:
        if x.size == 0:
            return
        if self.band is None:
            self.band = self.fraction * abs(float(x[0]))
            self.candidate = float(time[0])
        outside = np.flatnonzero(~(np.abs(x) <= self.band))
        if outside.size:
            last = outside[-1]
            self.candidate = float(time[last + 1]) if last + 1 < x.size else math.nan
        elif math.isnan(self.candidate):
            self.candidate = float(time[0])

    def value(self) -> float:
        return math.nan if not self.band else self.candidate


class _Moments:
    """Streaming sum of squares, count and peak of a signal (finite samples only)."""

    def __init__(self):
        self.sum_sq = 0.0
        self.count = 0
        self.peak = math.nan

    def update(self, x: np.ndarray) -> None:
        x = _finite(x)
        if x.size:
            self.sum_sq += float(np.dot(x, x))
            self.count += x.size
            p = float(np.max(np.abs(x)))
            self.peak = p if math.isnan(self.peak) else max(self.peak, p)

    @property
    def rms(self) -> float:
        return math.sqrt(self.sum_sq / self.count) if self.count else math.nan


class MetricsAccumulator:
    """All metrics of the module docstring, from chunks of rows (bounded memory).

    Parameters
    ----------
    columns : list of str
        Names of the columns of each chunk (the time is passed separately).
    step : float
        Sampling interval [s] of the rows.
    """

    _SIGNALS = ("body_displacement", "body_acceleration", "suspension_stroke",
                "tire_load_ratio", "actuator_force")

    def __init__(self, columns, step: float, z_max: float = Z_MAX):
        self.index = {name: list(columns).index(name) for name in self._SIGNALS}
        self.z_max = z_max
        self.moments = {name: _Moments() for name in self._SIGNALS}
        self.settling = _Settling(SETTLING_FRACTION)
        self.ratio_over_1 = 0
        self.ratio_count = 0
        self.fs = 1.0 / step
        self.wk_ok = self.fs > MIN_WK_SAMPLING_RATE
        if self.wk_ok:
            self._sos = iso2631.wk_sos(self.fs)
            self._zi = np.zeros((self._sos.shape[0], 2))
        self.wk_sum_sq = 0.0
        self.wk_sum_4 = 0.0
        self.wk_count = 0
        self.end_time = None

    def update(self, time: np.ndarray, chunk: np.ndarray) -> None:
        for name, i in self.index.items():
            self.moments[name].update(chunk[:, i])
        self.settling.update(time, chunk[:, self.index["body_displacement"]])
        ratio = chunk[:, self.index["tire_load_ratio"]]
        self.ratio_over_1 += int(np.count_nonzero(ratio >= 1.0))
        self.ratio_count += ratio.size
        acc = chunk[:, self.index["body_acceleration"]]
        if self.wk_ok:
            if np.all(np.isfinite(acc)):
                a_w, self._zi = sosfilt(self._sos, acc, zi=self._zi)
                self.wk_sum_sq += float(np.dot(a_w, a_w))
                self.wk_sum_4 += float(np.sum(a_w**4))
                self.wk_count += a_w.size
            else:
                self.wk_ok = False
        if time.size:
            self.end_time = float(time[-1])

    def result(self, *, diverged=False, diverged_time=None, success=True, message="") -> dict:
        m = self.moments
        metrics = {
            "body_displacement_rms": m["body_displacement"].rms,
            "body_displacement_peak": m["body_displacement"].peak,
            "body_acceleration_rms": m["body_acceleration"].rms,
            "body_acceleration_peak": m["body_acceleration"].peak,
            "body_acceleration_wk_rms": (math.sqrt(self.wk_sum_sq / self.wk_count)
                                         if self.wk_ok and self.wk_count else math.nan),
            "vdv": (self.wk_sum_4 / self.fs) ** 0.25 if self.wk_ok and self.wk_count else math.nan,
            "tire_load_ratio_peak": m["tire_load_ratio"].peak,
            "tire_load_ratio_time_over_1": (self.ratio_over_1 / self.ratio_count
                                            if self.ratio_count else math.nan),
            "suspension_stroke_peak": m["suspension_stroke"].peak,
            "suspension_stroke_limit": self.z_max,
            "actuator_force_rms": m["actuator_force"].rms,
            "actuator_force_peak": m["actuator_force"].peak,
            "settling_time": self.settling.value(),
        }
        metrics["pr2_satisfied"] = bool(metrics["tire_load_ratio_peak"] < 1.0)
        metrics["pr3_satisfied"] = bool(metrics["suspension_stroke_peak"] < self.z_max)
        metrics.update(diverged=bool(diverged), diverged_time=diverged_time,
                       success=bool(success), message=message, end_time=self.end_time)
        return metrics


def compute_metrics(result, z_max: float = Z_MAX) -> dict:
    """All metrics of the module docstring for a result held in memory (a
    :class:`cosim.engine.results.SimulationResult`)."""
    columns = list(MetricsAccumulator._SIGNALS)
    t = result.time
    step = float(t[1] - t[0]) if len(t) > 1 else 1.0
    acc = MetricsAccumulator(columns, step, z_max)
    acc.update(t, np.column_stack([np.asarray(result.signals[c], float) for c in columns]))
    return acc.result(diverged=result.diverged, diverged_time=result.diverged_time,
                      success=result.success, message=result.message)
