"""Convergence of the sampled-data controller, open loop on a fixed smooth measurement, as
the step h shrinks: first order with the "euler" integrator, second order with "ab2"."""

import math

import numpy as np
import pytest

from fmu_controller import AdaptiveSuspensionController, ControllerParameters

STEPS = (2e-3, 1e-3, 5e-4, 2.5e-4)
SAMPLE_TIMES = np.arange(1, 11) * 0.1  # every h divides 0.1 s
DURATION = 1.0
SCALED = {"fls_width": 2.0, "fls_input_scaling": (60.0, 6.0, 0.4)}  # Phi varies strongly


def signal(t):
    """A fixed smooth measurement (x1, x2, x2dot) of the sprung mass."""
    w1, w2 = 2 * math.pi * 1.1, 2 * math.pi * 3.7
    x1 = 0.05 * math.sin(w1 * t) + 0.02 * math.sin(w2 * t + 0.3)
    x2 = 0.05 * w1 * math.cos(w1 * t) + 0.02 * w2 * math.cos(w2 * t + 0.3)
    x2dot = -0.05 * w1**2 * math.sin(w1 * t) - 0.02 * w2**2 * math.sin(w2 * t + 0.3)
    return x1, x2, x2dot


def run(params, h):
    ctrl = AdaptiveSuspensionController(params, h)
    U = []
    samples = {round(t / h) for t in SAMPLE_TIMES}
    for k in range(round(DURATION / h)):
        ctrl.step(*signal(k * h))
        if k + 1 in samples:  # after step k the output is U(t_{k+1})
            U.append(ctrl.U)
    return np.array(U), ctrl.W_hat.copy(), ctrl.r_f


@pytest.mark.parametrize("integrator, order", [("euler", 1.0), ("ab2", 2.0)])
@pytest.mark.parametrize("label, params", [
    ("paper defaults (width 80)", ControllerParameters()),
    ("inputs scaled to the lattice, ft L=1", ControllerParameters(**SCALED, L=1.0)),
    ("inputs scaled to the lattice, zoh filters", ControllerParameters(**SCALED,
                                                                        filter_hold="zoh")),
])
def test_outputs_converge_at_the_integrators_order(label, params, integrator, order):
    """U is integrated from measurements given at the step instants: by explicit Euler the
    output converges at first order, by Adams-Bashforth (with the FOH filters and the
    midpoint rule for H, G) at second order; W_hat converges as well."""
    params = params.replace(integrator=integrator)
    results = [run(params, h) for h in STEPS]
    U_fine, W_fine, _ = results[-1]
    scale_U, scale_W = np.abs(U_fine).max(), max(np.abs(W_fine).max(), 1e-12)
    to_finest_U = [np.abs(U - U_fine).max() / scale_U for U, _, _ in results[:-1]]
    to_finest_W = [np.abs(W - W_fine).max() / scale_W for _, W, _ in results[:-1]]
    successive = [np.abs(a[0] - b[0]).max() / scale_U for a, b in zip(results, results[1:])]
    orders = [math.log2(a / b) for a, b in zip(successive, successive[1:])]
    print(f"\n{label}, {integrator}: max|U| = {scale_U:.4g} N; relative difference to "
          f"h = 0.25 ms: U " + ", ".join(f"{d:.3g}" for d in to_finest_U) + "; W_hat "
          + ", ".join(f"{d:.3g}" for d in to_finest_W)
          + " (h = 2, 1, 0.5 ms); observed order from successive halvings: "
          + ", ".join(f"{p:.2f}" for p in orders))
    assert to_finest_U[0] > to_finest_U[1] > to_finest_U[2]
    assert to_finest_W[0] > to_finest_W[1] > to_finest_W[2]
    assert all(p > order - 0.2 for p in orders) and abs(orders[-1] - order) < 0.3
    assert to_finest_U[1] < (0.05 if order == 1.0 else 0.005)  # at 1 ms
