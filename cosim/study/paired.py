"""Is a controller better than passive? A paired comparison over the road seeds.

In the comfort study (:mod:`cosim.study.comfort`) every controller drives the same road for
a given seed, so the seeds pair the runs: the question is whether the controller's metric is
below passive's seed by seed, not whether two clouds of values overlap. With the paired
differences :math:`d_s = m_s^{ctrl} - m_s^{passive}` over the :math:`n` seeds where both runs
neither diverged nor failed, the rule is

* :math:`n < 2`: no verdict. One seed has no spread, so nothing can be said about
  significance ("one seed: no spread, no verdict on significance").
* :math:`n \\ge 2`: the one-sided paired t-test of :math:`H_0: E[d] \\ge 0` against
  :math:`H_1: E[d] < 0` (``scipy.stats.ttest_1samp(d, 0, alternative="less")``, the same
  as ``ttest_rel``) gives the p-value; when every :math:`d_s` is the same (no spread of the
  differences) the t statistic is infinite and p is 0 if they are negative, 1 otherwise.
* The controller is **better** when :math:`p <` :data:`ALPHA` **and** its mean is below
  passive's by more than ``rel_tol`` (a difference below it counts as none), and none of
  its runs in the condition diverged or failed.

With two or three seeds the test has one or two degrees of freedom; it can still reject
when the differences are consistent (e.g. every seed 2.4 % lower, give or take 0.1 %).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: Significance level of the one-sided paired test.
ALPHA = 0.05
#: What the verdict says when there is one seed.
ONE_SEED = "one seed: no spread, no verdict on significance"
#: Relative spread of the paired differences below which they count as all the same
#: (``ttest_1samp`` would lose its precision and warn).
SAME_DIFFERENCE_RTOL = 1e-12


@dataclass(frozen=True)
class PairedComparison:
    """A controller against passive in one condition, paired over the seeds."""

    seeds: int
    """Seeds where both runs neither diverged nor failed (the pairs)."""
    relative_difference: float
    """Mean over the pairs of the controller's metric, over passive's, minus 1 (NaN: none)."""
    p_value: float
    """One-sided p-value of "the controller's metric is lower" (NaN when not judged)."""
    better: bool
    reason: str = ""
    """Why there is no verdict, or what prevents "better" ("" when judged)."""

    @property
    def judged(self) -> bool:
        return math.isfinite(self.p_value)

    def text(self) -> str:
        """``"-2.4 %, p = 0.003"``, or ``"n/a (one seed: ...)"``."""
        if not self.judged:
            return f"n/a ({self.reason})"
        out = f"{100 * self.relative_difference:+.1f} %, p = {self.p_value:.2g}"
        return out + (f" ({self.reason})" if self.reason else "")


def paired_comparison(controller: Mapping[int, float], passive: Mapping[int, float], *,
                      failed: int = 0, rel_tol: float = 0.01,
                      alpha: float = ALPHA) -> PairedComparison:
    """Compare ``controller`` with ``passive`` seed by seed (``{seed: metric}`` of the runs
    that neither diverged nor failed; ``failed``: how many runs of the controller in the
    condition did). See the module docstring for the rule."""
    seeds = sorted(s for s in set(controller) & set(passive)
                   if math.isfinite(controller[s]) and math.isfinite(passive[s]))
    c = np.array([controller[s] for s in seeds], dtype=float)
    p = np.array([passive[s] for s in seeds], dtype=float)
    lost = f"{failed} run(s) diverged or failed" if failed else ""
    if len(seeds) == 0:
        return PairedComparison(0, math.nan, math.nan, False, lost or "no seed ran")
    relative = float(c.mean() / p.mean() - 1.0) if p.mean() else math.nan
    if len(seeds) == 1:
        return PairedComparison(1, relative, math.nan, False,
                                ONE_SEED + (f"; {lost}" if lost else ""))
    d = c - p
    if np.ptp(d) <= SAME_DIFFERENCE_RTOL * float(np.max(np.abs(d))):
        p_value = 0.0 if d[0] < 0 else 1.0
    else:
        p_value = float(stats.ttest_1samp(d, 0.0, alternative="less").pvalue)
    better = (not failed and p_value < alpha and c.mean() < p.mean() * (1.0 - rel_tol))
    return PairedComparison(len(seeds), relative, p_value, better, lost)
