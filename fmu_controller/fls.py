r"""Fuzzy logic system regressor, equations (7)-(9) of the paper.

Each rule :math:`j` has a centre :math:`\varsigma_j` on a regular lattice, the product of
one centre set per input, enumerated in ``itertools.product(*centres)`` order (the last
input varies fastest, i.e. C order of an array of shape ``(m_1, ..., m_n)``).
With the scaled input :math:`\bar x_i = s_i x_i` the Gaussian membership (7) and the
normalised regressor of the centre-average defuzzifier (8) are

.. math::

    \xi_j(x) = \exp\left(-\frac{|\bar x - \varsigma_j|^2}{\sigma^2}\right), \qquad
    \Phi_j(x) = \frac{\xi_j(x)}{\sum_{l=1}^{\gamma} \xi_l(x)}, \qquad y = W^T \Phi(x). (9)

Because the exponent is a sum over inputs, :math:`\xi_j` is a product of one-dimensional
Gaussians :math:`g_i(\varsigma_{ji})`, and on a full lattice the normaliser is the product
of the one-dimensional sums. So :math:`\Phi` is the outer product of the per-input
normalised factors :math:`g_i / \sum g_i`; it sums to one by construction.

Each factor is shifted by its largest member before the exponential:
:math:`(\bar x_i - c)^2 - (\bar x_i - c^*)^2 = (c - c^*)(c + c^* - 2\bar x_i)` with
:math:`c^*` the centre nearest to :math:`\bar x_i`, found by bisecting the midpoints of the
sorted centres (comparisons only, so no round-off ties far away). The nearest centre gets
:math:`\exp(0) = 1`, so every normaliser is at least one and far-away inputs give a
one-hot regressor instead of 0/0. The per-input sums are multiplied and applied once, to
the last factor.
"""

from __future__ import annotations

import bisect
import itertools
import math
import struct
from collections.abc import Sequence

import numpy as np

__all__ = ["FuzzyBasis"]

_bisect = bisect.bisect


class FuzzyBasis:
    """Normalised Gaussian regressor Phi(x) on a lattice of rule centres, (7)-(9).

    Parameters
    ----------
    centres : sequence of sequences of float
        One non-empty sequence of centres per input [scaled input units].
    width : float
        Width sigma of (7), entering as ``exp(-d^2 / sigma^2)`` [scaled input units].
    input_scaling : sequence of float, optional
        Factor ``s_i`` applied to each input before (7); default all ones.

    Notes
    -----
    :meth:`evaluate` allocates no arrays; the one-dimensional factors are computed with
    scalar ``math`` calls in plain loops (cheaper than numpy, or comprehensions, for four
    values), packed into one buffer and combined by ``n - 1`` BLAS outer products into
    preallocated buffers.
    """

    def __init__(self, centres: Sequence[Sequence[float]], width: float,
                 input_scaling: Sequence[float] | None = None):
        self.centres = tuple(tuple(float(c) for c in cs) for cs in centres)
        if not self.centres or not all(self.centres):
            raise ValueError(f"Every input needs at least one centre; got {centres!r}.")
        self.width = float(width)
        if not (math.isfinite(self.width) and self.width > 0):
            raise ValueError(f"The width sigma must be finite and > 0; got {width!r}.")
        self.n_inputs = len(self.centres)
        if input_scaling is None:
            input_scaling = (1.0,) * self.n_inputs
        self.input_scaling = tuple(float(s) for s in input_scaling)
        if len(self.input_scaling) != self.n_inputs:
            raise ValueError(f"input_scaling has {len(self.input_scaling)} entries; the "
                             f"basis has {self.n_inputs} inputs.")
        self.shape = tuple(len(cs) for cs in self.centres)
        self.n_rules = math.prod(self.shape)

        # Work in units of sigma: u_i = s_i x_i / sigma, centres c / sigma. Per input keep
        # (gain, centres in lattice order, sorted centres, midpoints between sorted centres,
        # factor buffer); the nearest centre is found by bisecting the midpoints.
        # All factors live in one buffer, filled from one list per evaluation by one
        # struct.pack_into (native doubles = float64; cheaper than numpy's list conversion).
        self._all_factors = np.empty(sum(self.shape))
        self._pack_factors = struct.Struct(f"{sum(self.shape)}d").pack_into
        self._factor_bytes = memoryview(self._all_factors).cast("B")
        ends = list(itertools.accumulate(self.shape))
        self._inputs = []
        for s, cs, end in zip(self.input_scaling, self.centres, ends):
            scaled = tuple(c / self.width for c in cs)
            ordered = sorted(set(scaled))
            midpoints = [(a + b) / 2 for a, b in zip(ordered, ordered[1:])]
            self._inputs.append((s / self.width, scaled, ordered, midpoints,
                                 self._all_factors[end - len(cs):end]))
        # The lattice product g_0 x g_1 x ... is a chain of BLAS outer products
        # (p, 1) @ (1, m_i) -> (p, m_i), the last one written into the output.
        self._rows = [factor.reshape(1, -1) for *_, factor in self._inputs]
        sizes = [math.prod(self.shape[:i + 1]) for i in range(self.n_inputs)]
        self._products = [np.empty((sizes[i - 1], self.shape[i]))
                          for i in range(1, self.n_inputs - 1)]
        self._columns = [self._inputs[0][-1].reshape(-1, 1)] + [
            product.reshape(-1, 1) for product in self._products]
        # (bound ndarray.dot method of the left factor, right factor, product): the method
        # skips the __array_function__ dispatch of np.dot
        self._chain = [(column.dot, row, product) for column, row, product
                       in zip(self._columns, self._rows[1:], self._products)]
        self._last_factors = ((self._columns[-1].dot, self._rows[-1]) if self.n_inputs > 1
                              else None)
        self._out = np.empty(self.n_rules)
        self._last_shape = (sizes[-2], self.shape[-1]) if self.n_inputs > 1 else None
        self._out_last = self._out.reshape(self._last_shape) if self.n_inputs > 1 else None
        self._out_views = {}  # id(out) -> (out, its 2-D view), for outs passed repeatedly

    def lattice(self) -> np.ndarray:
        """Rule centres, shape ``(n_rules, n_inputs)``, in the order of :meth:`evaluate`."""
        return np.array(list(itertools.product(*self.centres)), dtype=float)

    def evaluate(self, x: Sequence[float], out: np.ndarray | None = None) -> np.ndarray:
        """Evaluate the normalised regressor Phi(x) (8).

        Parameters
        ----------
        x : sequence of float
            One unscaled value per input; must be finite.
        out : ndarray, optional
            C-contiguous float64 array of length ``n_rules`` to write into. Without it the
            result is written into an internal buffer that the next call overwrites.

        Returns
        -------
        ndarray
            Phi, non-negative, summing to one.
        """
        exp = math.exp
        total = 1.0
        memberships = []
        append = memberships.append
        for value, (gain, centres, ordered, midpoints, _) in zip(x, self._inputs):
            u = value * gain
            nearest = ordered[_bisect(midpoints, u)]
            twice_u_minus_nearest = 2.0 * u - nearest
            factor_sum = 0.0
            for c in centres:
                # -(u - c)^2 + (u - c*)^2 = (c - c*) (2u - c - c*) <= 0, exactly 0 at c = c*.
                g = exp((c - nearest) * (twice_u_minus_nearest - c))
                append(g)
                factor_sum += g
            total *= factor_sum
        # Normalise once, through the last factor: Phi sums to one.
        inverse_total = 1.0 / total
        last = self.shape[-1]
        memberships[-last:] = [m * inverse_total for m in memberships[-last:]]
        self._pack_factors(self._factor_bytes, 0, *memberships)
        if self.n_inputs == 1:
            if out is None:
                out = self._out
            out[:] = self._inputs[0][-1]
            return out
        if out is None:
            out, out_last = self._out, self._out_last
        else:
            cached = self._out_views.get(id(out))
            if cached is not None and cached[0] is out:
                out_last = cached[1]
            else:
                if not (out.dtype == np.float64 and out.shape == (self.n_rules,)
                        and out.flags.c_contiguous):
                    raise ValueError(f"out must be a C-contiguous float64 array of shape "
                                     f"({self.n_rules},).")
                out_last = out.reshape(self._last_shape)  # a view, written in place
                if len(self._out_views) >= 8:
                    self._out_views.clear()
                self._out_views[id(out)] = (out, out_last)
        for column_dot, row, product in self._chain:
            column_dot(row, product)
        column_dot, row = self._last_factors
        column_dot(row, out_last)
        return out
