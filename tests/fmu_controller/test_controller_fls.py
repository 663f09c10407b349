"""Fuzzy basis (7)-(9): normalisation, the direct formula, lattice order, robustness."""

import itertools
import math

import numpy as np
import pytest

from fmu_controller import FuzzyBasis

PAPER_CENTRES = (-4.0, -3.0, 3.0, 4.0)


def phi_by_hand(x, centres, width, scaling):
    """(7)-(8) written out: one exp per rule over the product lattice, then normalise."""
    xs = [s * v for s, v in zip(scaling, x)]
    xi = [math.exp(-sum((a - c) ** 2 for a, c in zip(xs, centre)) / width**2)
          for centre in itertools.product(*centres)]
    total = sum(xi)
    return np.array([v / total for v in xi])


@pytest.mark.parametrize("x, width, scaling", [
    ((0.0, 0.0, 0.0), 1.0, (1.0, 1.0, 1.0)),
    ((-3.7, 0.4, 3.2), 1.0, (1.0, 1.0, 1.0)),
    ((1.0, -2.0, 0.5), 2.5, (2.0, 1.5, 4.0)),
    ((0.06, 0.5, -5.0), 80.0, (1.0, 1.0, 1.0)),   # the paper's width, physical magnitudes
    ((120.0, -300.0, 45.0), 80.0, (1.0, 1.0, 1.0)),
])
def test_phi_matches_direct_formula_and_sums_to_one(x, width, scaling):
    centres = (PAPER_CENTRES,) * 3
    basis = FuzzyBasis(centres, width, scaling)
    phi = basis.evaluate(x).copy()
    assert phi.shape == (64,)
    np.testing.assert_allclose(phi.sum(), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(phi, phi_by_hand(x, centres, width, scaling), rtol=1e-12,
                               atol=1e-300)


def test_ragged_lattice_and_product_order():
    centres = ((-1.0, 1.0), (-2.0, 0.0, 2.0), (0.5,))
    basis = FuzzyBasis(centres, 1.3)
    assert basis.n_rules == 6
    np.testing.assert_array_equal(basis.lattice(), np.array(list(itertools.product(*centres))))
    x = (0.3, -0.8, 2.0)
    np.testing.assert_allclose(basis.evaluate(x), phi_by_hand(x, centres, 1.3, (1, 1, 1)),
                               rtol=1e-12)


def test_single_input_basis():
    basis = FuzzyBasis((PAPER_CENTRES,), 1.0)
    np.testing.assert_allclose(basis.evaluate((3.4,)),
                               phi_by_hand((3.4,), (PAPER_CENTRES,), 1.0, (1,)), rtol=1e-12)


def test_far_away_inputs_give_one_hot_not_nan():
    basis = FuzzyBasis((PAPER_CENTRES,) * 3, 0.5)
    # exp(-(1e3)^2 / 0.25) underflows to 0 for every rule in the direct formula: 0/0.
    phi = basis.evaluate((1e3, -1e3, 1e150)).copy()
    assert np.all(np.isfinite(phi))
    np.testing.assert_allclose(phi.sum(), 1.0, atol=1e-14)
    expected = np.zeros(64)
    expected[list(itertools.product(PAPER_CENTRES, repeat=3)).index((4.0, -4.0, 4.0))] = 1.0
    np.testing.assert_array_equal(phi, expected)


def test_out_argument_and_internal_buffer():
    basis = FuzzyBasis((PAPER_CENTRES,) * 3, 1.0)
    out = np.empty(64)
    returned = basis.evaluate((0.1, 0.2, 0.3), out=out)
    assert returned is out
    internal = basis.evaluate((0.1, 0.2, 0.3))
    np.testing.assert_array_equal(internal, out)
    assert basis.evaluate((3.0, 3.0, 3.0)) is internal  # same buffer, overwritten


def test_paper_width_makes_the_basis_nearly_uniform():
    """Documented finding: with sigma = 80 and centres within +-4, Phi_j stays within a few
    percent of 1/64 for |x1| <= 0.2 m, |x2| <= 2 m/s, |x2dot| <= 20 m/s^2."""
    basis = FuzzyBasis((PAPER_CENTRES,) * 3, 80.0)
    rng = np.random.default_rng(0)
    samples = np.column_stack([rng.uniform(-0.2, 0.2, 500), rng.uniform(-2, 2, 500),
                               rng.uniform(-20, 20, 500)])
    worst = max(np.max(np.abs(basis.evaluate(x) * 64 - 1)) for x in samples)
    print(f"\nsigma = 80: max |64 Phi_j - 1| over 500 samples = {worst:.4f}")
    assert worst < 0.05


def test_rejects_bad_construction():
    with pytest.raises(ValueError, match="width"):
        FuzzyBasis((PAPER_CENTRES,), 0.0)
    with pytest.raises(ValueError, match="centre"):
        FuzzyBasis(((),), 1.0)
    with pytest.raises(ValueError, match="input_scaling"):
        FuzzyBasis((PAPER_CENTRES,), 1.0, (1.0, 2.0))
