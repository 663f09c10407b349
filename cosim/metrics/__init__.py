"""Metrics of a run: the paper's performance requirements PR1-PR3 and the ISO 2631-1
comfort measures, computed while the run streams (``accumulator``), with the ISO 2631-1
W_k weighting filter (``iso2631``)."""

from cosim.metrics.accumulator import (
                                       METRIC_NAMES,
                                       METRIC_UNITS,
                                       Z_MAX,
                                       MetricsAccumulator,
                                       compute_metrics,
                                       metric_label,
                                       settling_time,
)

__all__ = ["METRIC_NAMES", "METRIC_UNITS", "MetricsAccumulator", "Z_MAX", "compute_metrics",
           "metric_label", "settling_time"]
