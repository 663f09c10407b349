"""Filters (26) and the auxiliary matrix H (28): time constants, exactness, symmetry."""

import math

import numpy as np
import pytest

from fmu_controller import AdaptiveSuspensionController, ControllerParameters, FiniteTimeEstimator
from fmu_controller.filters import forgetting_coefficients, lowpass_coefficients

ONE_MINUS_INV_E = 1.0 - math.exp(-1.0)


@pytest.mark.parametrize("hold", ["foh", "zoh"])
@pytest.mark.parametrize("h", [1e-4, 2.5e-4, 1e-3])
def test_every_controller_filter_has_time_constant_kappa(hold, h):
    """Constant measurements, e_u = 0 and W_hat = 0 make r, Ntilde, S, Phi and Udot
    constant from t = 0; each filter state at t = kappa is 1 - 1/e of its input."""
    kappa = 1e-3
    params = ControllerParameters(kappa=kappa, law="frozen", delay_compensation=False,
                                  filter_hold=hold, fls_width=1.0)
    ctrl = AdaptiveSuspensionController(params, h)
    x1, x2, x2dot = 0.03, -0.2, 1.5
    steps_to_kappa = round(kappa / h)
    for _ in range(steps_to_kappa + 1):  # the last call computes at t_k = kappa
        ctrl.step(x1, x2, x2dot)
    S = params.K * x1 + x2
    Sdot = params.K * x2 + x2dot
    r = Sdot + params.Lambda * S
    Ntilde = params.K * x2dot + params.Lambda * Sdot + S + r
    Udot = -params.m_s_nominal * (params.k_s + 1) * r
    for name, value in (("r_f", r), ("Ntilde_f", Ntilde), ("S_f", S), ("Udot_f", Udot)):
        np.testing.assert_allclose(getattr(ctrl, name), ONE_MINUS_INV_E * value, rtol=1e-12,
                                   err_msg=name)
    np.testing.assert_allclose(ctrl.Phi_f, ONE_MINUS_INV_E * ctrl.Phi, rtol=1e-12)
    for _ in range(round(20 * kappa / h)):  # steady state after 20 kappa
        ctrl.step(x1, x2, x2dot)
    np.testing.assert_allclose([ctrl.r_f, ctrl.S_f, ctrl.Udot_f], [r, S, Udot], rtol=1e-8)


def test_foh_filter_is_exact_for_a_ramp():
    """kappa x_f' + x_f = t, x_f(0) = 0 has x_f = t - kappa (1 - exp(-t/kappa)); the
    filtered derivative (u - x_f)/kappa -> 1 (the unit DC gain that V (28) relies on)."""
    kappa, h = 1e-3, 1e-3
    c = lowpass_coefficients(kappa, h, "foh")
    state, times = 0.0, h * np.arange(1, 21)
    exact = times - kappa * (1 - np.exp(-times / kappa))
    got = []
    for t in times:
        state = c.advance(state, t, t - h)
        got.append(state)
    np.testing.assert_allclose(got, exact, rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose((times[-1] - got[-1]) / kappa, 1.0, atol=1e-8)


def test_zoh_filtered_derivative_is_biased_at_h_equal_kappa():
    """Why "foh" is the default: with held inputs the filtered derivative (r - r_f)/kappa
    of a ramp converges to h / (kappa (1 - e^{-h/kappa})) = 1.582 instead of 1."""
    kappa = h = 1e-3
    c = lowpass_coefficients(kappa, h, "zoh")
    state = 0.0
    for k in range(1, 40):
        state = c.advance(state, k * h, (k - 1) * h)
    derivative = (39 * h - state) / kappa
    expected = (h / kappa) / (1 - math.exp(-h / kappa))
    print(f"\nzoh filtered derivative of a unit ramp at h = kappa: {derivative:.4f}")
    np.testing.assert_allclose(derivative, expected, rtol=1e-9)
    assert derivative > 1.5


def test_coefficients_are_stable_and_have_unit_dc_gain():
    for ratio in (1e-6, 0.1, 1.0, 2.0, 50.0):
        for hold in ("foh", "zoh"):
            c = lowpass_coefficients(1.0, ratio, hold)
            assert 0 <= c.a < 1
            np.testing.assert_allclose(c.b0 + c.b1, 1 - c.a, rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError):
        lowpass_coefficients(0.0, 1e-3)
    with pytest.raises(ValueError):
        lowpass_coefficients(1e-3, 1e-3, "cubic")


def test_H_reaches_outer_product_over_ell_with_time_constant_one_over_ell():
    ell, h = 2.0, 1e-3
    estimator = FiniteTimeEstimator(5, h, Gamma=0.0, L=0.0, ell=ell, law="frozen")
    Phi_f = np.array([0.1, 0.2, 0.3, 0.15, 0.25])
    target = np.outer(Phi_f, Phi_f) / ell
    for _ in range(round(1 / (ell * h))):
        estimator.accumulate(Phi_f, 0.0)
    np.testing.assert_allclose(estimator.H, ONE_MINUS_INV_E * target, rtol=1e-11)
    for _ in range(round(19 / (ell * h))):
        estimator.accumulate(Phi_f, 0.0)
    np.testing.assert_allclose(estimator.H, target, rtol=3e-9)
    decay, weight = forgetting_coefficients(ell, h)
    np.testing.assert_allclose([decay, weight], [math.exp(-ell * h), (1 - decay) / ell],
                               rtol=1e-13)


def test_H_stays_symmetric_positive_semidefinite_along_a_random_run():
    rng = np.random.default_rng(7)
    params = ControllerParameters(fls_width=1.0, pe_check_interval=1e-3)  # every step
    ctrl = AdaptiveSuspensionController(params, 1e-3)
    for k in range(3000):
        t = k * 1e-3
        ctrl.step(3 * math.sin(5 * t) + rng.normal(0, 0.5), 4 * math.cos(7 * t),
                  rng.normal(0, 3))
        if k % 500 == 499:
            H = ctrl.estimator.H
            np.testing.assert_array_equal(H, H.T)  # bitwise symmetric
            eigenvalues = np.linalg.eigvalsh(H)
            assert eigenvalues[0] >= -1e-12 * eigenvalues[-1]
            np.testing.assert_allclose(ctrl.lambda_min_H, eigenvalues[0],
                                       atol=1e-12 * eigenvalues[-1])
    assert eigenvalues[-1] > 0
