"""Adaptive laws (28)-(32): identity (30), projection, guard, and convergence of W_hat."""

import math

import numpy as np
import pytest

from fmu_controller import FiniteTimeEstimator, FuzzyBasis
from fmu_controller.filters import lowpass_coefficients

CENTRES = (-4.0, -3.0, 3.0, 4.0)


def random_regressor_run(rng, n, steps):
    """A smooth positive sequence of Phi_f vectors that sum to one."""
    base = rng.uniform(0.2, 1.0, (3, n))
    for k in range(steps):
        weights = base[0] + base[1] * math.sin(0.01 * k) + base[2] * math.cos(0.023 * k) ** 2
        yield weights / weights.sum()


@pytest.mark.parametrize("law", ["frozen", "ft", "emod", "gradient"])
def test_identity_30_O_equals_minus_H_times_weight_error(law):
    """With V = W^T Phi_f (chi = 0), O = H W_hat - G = -H (W - W_hat) at every step,
    whatever the law does to W_hat."""
    rng = np.random.default_rng(3)
    n = 16
    W = rng.normal(0, 10, n)
    estimator = FiniteTimeEstimator(n, 1e-3, Gamma=30.0, L=0.5, ell=1.0, law=law, nu=1e-3,
                                    W_initial=rng.normal(0, 5, n))
    for k, Phi_f in enumerate(random_regressor_run(rng, n, 3000)):
        estimator.accumulate(Phi_f, float(W @ Phi_f))
        W_hat_before = estimator.W_hat.copy()
        estimator.update(Phi_f, r=0.3 * math.sin(0.05 * k))
        if k % 250 == 0:
            expected = -estimator.H @ (W - W_hat_before)
            np.testing.assert_allclose(estimator.O, expected, rtol=1e-9,
                                       atol=1e-12 * np.abs(expected).max())
            np.testing.assert_allclose(estimator.O_norm, np.linalg.norm(expected), rtol=1e-9)
            np.testing.assert_allclose(estimator.G, estimator.H @ W, rtol=1e-9)


def test_leakage_matches_32():
    rng = np.random.default_rng(4)
    estimator = FiniteTimeEstimator(8, 1e-3, Gamma=1.0, L=0.2, ell=1.0, law="ft",
                                    W_initial=rng.normal(0, 1, 8))
    for Phi_f in random_regressor_run(rng, 8, 500):
        estimator.accumulate(Phi_f, float(Phi_f.sum()))
    O = estimator.compute_O().copy()
    H = estimator.H
    np.testing.assert_allclose(estimator.leakage(), 0.2 * O + 0.2 * H @ O / np.linalg.norm(O),
                               rtol=1e-12)


def test_one_euler_step_of_each_law():
    rng = np.random.default_rng(5)
    n, h, Gamma, L, nu, sigma_m = 6, 1e-3, 30.0, 0.1, 0.01, 0.02
    Phi_fs = list(random_regressor_run(rng, n, 200))
    Phi, r, W0 = Phi_fs[-1], -0.7, rng.normal(0, 2, n)
    results = {}
    for law in ("ft", "emod", "sigma", "gradient", "frozen"):
        est = FiniteTimeEstimator(n, h, Gamma=Gamma, L=L, ell=1.0, law=law, nu=nu,
                                  sigma_m=sigma_m, W_initial=W0)
        for Phi_f in Phi_fs:
            est.accumulate(Phi_f, 1.0)
        H, G = est.H.copy(), est.G.copy()
        est.update(Phi, r)
        results[law] = est.W_hat.copy()
    O = H @ W0 - G
    M = L * O + L * H @ O / np.linalg.norm(O)
    expected = {"ft": W0 + h * Gamma * (Phi * r - M),
                "emod": W0 + h * Gamma * (Phi * r - nu * abs(r) * W0),
                "sigma": W0 + h * Gamma * (Phi * r - sigma_m * W0),
                "gradient": W0 + h * Gamma * Phi * r,
                "frozen": W0}
    for law, value in expected.items():
        np.testing.assert_allclose(results[law], value, rtol=1e-12, err_msg=law)


def test_guard_makes_leakage_vanish_at_O_equal_zero():
    estimator = FiniteTimeEstimator(4, 1e-3, Gamma=30.0, L=1.0, ell=1.0, law="ft")
    Phi = np.full(4, 0.25)
    estimator.update(Phi, 0.0)  # H = G = 0, W_hat = 0: O = 0 exactly
    assert estimator.O_norm == 0.0
    np.testing.assert_array_equal(estimator.W_hat, np.zeros(4))
    np.testing.assert_array_equal(estimator.leakage(), np.zeros(4))


@pytest.mark.parametrize("integrator", ["ab2", "euler"])
def test_projection_keeps_weights_in_the_ball(integrator):
    W_max = 5.0
    est = FiniteTimeEstimator(4, 1e-2, Gamma=100.0, L=0.0, ell=1.0, law="gradient",
                              W_max=W_max, integrator=integrator)
    Phi = np.array([0.7, 0.1, 0.1, 0.1])
    for _ in range(200):
        est.update(Phi, 10.0)  # pushes outward along Phi without bound
        assert est.W_norm <= W_max * (1 + 1e-12)
    np.testing.assert_allclose(est.W_norm, W_max, rtol=1e-12)
    np.testing.assert_allclose(est.W_hat / W_max, Phi / np.linalg.norm(Phi), rtol=1e-9)
    # Inward: leaves the boundary at once. (h Gamma = 1 is a huge step: with r = -10 the
    # Adams-Bashforth step, 1.5 g_k - 0.5 g_k-1 = -20 Phi, would cross the ball.)
    est.update(Phi, -1.0)
    assert est.W_norm < W_max * (1 - 1e-3)
    frozen = FiniteTimeEstimator(4, 1e-2, Gamma=100.0, L=0.0, ell=1.0, law="frozen",
                                 W_initial=np.ones(4))
    frozen.update(Phi, 10.0)
    np.testing.assert_array_equal(frozen.W_hat, np.ones(4))


# --- convergence on a synthetic problem where the theory applies ----------------------------

STEP = 2e-3
DURATION = 60.0
CHECKPOINTS = (15.0, 30.0, 45.0, 60.0)


def triangle(t, frequency):
    return (2 / math.pi) * math.asin(math.sin(2 * math.pi * frequency * t))


def weight_error_history(law, L, Gamma=30.0, k_s=100.0, nu=5e-4, integrator="ab2"):
    """Relative weight error |W - W_hat| / |W| along a noise-free regression.

    Two triangle-wave inputs sweep [-4.6, 4.6], a 16-rule lattice (centres -4, -3, 3, 4,
    width 1). Phi_f and V = W^T Phi_f (chi = 0) come from the exact "foh" kappa filter;
    r follows the closed-loop error dynamics (25) without Ntilde, S and eps:
    r_dot = W_tilde^T Phi - (k_s + 2) r, integrated exactly for a held right-hand side.
    """
    basis = FuzzyBasis((CENTRES, CENTRES), 1.0)
    n = basis.n_rules
    W = np.random.default_rng(1).normal(0.0, 10.0, n)
    est = FiniteTimeEstimator(n, STEP, Gamma=Gamma, L=L, ell=1.0, law=law, nu=nu,
                              W_max=1e4, integrator=integrator)
    filt = lowpass_coefficients(1e-3, STEP, "foh")
    Phi_f, Phi_prev, r = np.zeros(n), np.zeros(n), 0.0
    decay = math.exp(-(k_s + 2) * STEP)
    steps = round(DURATION / STEP)
    error = np.empty(steps)
    lambda_min = []
    W_norm = np.linalg.norm(W)
    for k in range(steps):
        t = k * STEP
        Phi = basis.evaluate((4.6 * triangle(t, 1.0), 4.6 * triangle(t, 3.7))).copy()
        if k > 0:
            Phi_f = filt.a * Phi_f + filt.b0 * Phi + filt.b1 * Phi_prev
            est.accumulate(Phi_f, float(W @ Phi_f))
        W_tilde_Phi = float((W - est.W_hat) @ Phi)
        est.update(Phi, r)
        r = decay * r + (1 - decay) / (k_s + 2) * W_tilde_Phi
        Phi_prev = Phi
        error[k] = np.linalg.norm(W - est.W_hat) / W_norm
        if k % 500 == 0 and t >= 2.0:
            lambda_min.append(est.refresh_lambda_min())
    return error, min(lambda_min)


def time_to_reach(error, level):
    below = np.nonzero(error < level)[0]
    return below[0] * STEP if below.size else math.inf


@pytest.mark.parametrize("integrator", ["ab2", "euler"])
def test_finite_time_law_beats_gradient_and_e_modification(integrator):
    """The property behind Theorem 2, on a problem where it must hold (PE, chi = 0).

    Measured (printed with pytest -s): at the paper's Gamma = 30, L = 0.01 the ft law is
    ahead of the gradient law at every checkpoint but nothing reaches 10 % error within
    60 s (the leakage gain Gamma L lambda(H) is small); with L = 1 the ft law reaches 10 %
    in about 14 s and 1 % in about 21 s, then chatters at ~2e-4 with the Euler step and
    ~3e-4 with Adams-Bashforth (the discrete sliding term), while gradient and
    e-modification are still near 80 %. Without noise the e-modification leak vanishes
    with r, so e-mod is only slower, not biased, here.
    """
    runs = {"gradient": weight_error_history("gradient", 0.0, integrator=integrator),
            "emod": weight_error_history("emod", 0.0, integrator=integrator),
            "ft L=0.01": weight_error_history("ft", 0.01, integrator=integrator),
            "ft L=1": weight_error_history("ft", 1.0, integrator=integrator)}
    print(f"\n{integrator}: lambda_min(H) over the run (after 2 s) >= {runs['gradient'][1]:.3g} s")
    for name, (error, _) in runs.items():
        at = [error[round(t / STEP) - 1] for t in CHECKPOINTS]
        print(f"{name:10s} |W_tilde|/|W| at {CHECKPOINTS} s: "
              + ", ".join(f"{e:.3g}" for e in at)
              + f"; t(50%) = {time_to_reach(error, 0.5):.2f} s, "
              f"t(10%) = {time_to_reach(error, 0.1):.2f} s, "
              f"t(1%) = {time_to_reach(error, 0.01):.2f} s, "
              f"mean of last 5 s = {error[-round(5 / STEP):].mean():.3g}")
    assert runs["gradient"][1] > 1e-4  # persistently exciting
    gradient, emod = runs["gradient"][0], runs["emod"][0]
    ft_paper, ft_large = runs["ft L=0.01"][0], runs["ft L=1"][0]
    for t in CHECKPOINTS:
        k = round(t / STEP) - 1
        assert ft_paper[k] < gradient[k] and ft_large[k] < ft_paper[k]
        assert ft_paper[k] < emod[k]
    assert time_to_reach(ft_large, 0.1) < 30.0
    assert time_to_reach(gradient, 0.1) == math.inf and time_to_reach(emod, 0.1) == math.inf
    assert ft_large[-round(5 / STEP):].max() < 1e-3
    assert emod[-1] > 100 * ft_large[-1]
