"""The sampled-data controller: state, reset, delay compensator, step contract, limits."""

import math
import timeit

import numpy as np
import pytest
from support.controller_replay import TRACE_SIGNALS, replay

from fmu_controller import (
    AdaptiveSuspensionController,
    ControllerDivergenceError,
    ControllerParameters,
    ControllerStepError,
)

H = 1e-3


def measurements(k, h=H):
    """A smooth synthetic sprung-mass motion and its exact derivatives at t = k h."""
    t = k * h
    w1, w2 = 2 * math.pi * 1.3, 2 * math.pi * 4.1
    x1 = 0.04 * math.sin(w1 * t) + 0.01 * math.cos(w2 * t)
    x2 = 0.04 * w1 * math.cos(w1 * t) - 0.01 * w2 * math.sin(w2 * t)
    x2dot = -0.04 * w1**2 * math.sin(w1 * t) - 0.01 * w2**2 * math.cos(w2 * t)
    return x1, x2, x2dot


def run(ctrl, first, count):
    outputs = []
    for k in range(first, first + count):
        ctrl.step(*measurements(k))
        outputs.append((ctrl.U, ctrl.r, ctrl.V, ctrl.e_u, ctrl.O_norm, ctrl.lambda_min_H,
                        ctrl.W_hat.copy()))
    return outputs


def assert_bitwise_equal(a, b):
    assert len(a) == len(b)
    for row_a, row_b in zip(a, b):
        for x, y in zip(row_a, row_b):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("params", [
    ControllerParameters(),
    ControllerParameters(fls_width=0.05, tau_nominal=0.0125, U_max=200.0, law="emod",
                         pe_check_interval=0.007),
])
def test_snapshot_round_trip_is_bitwise(params):
    ctrl = AdaptiveSuspensionController(params, H)
    run(ctrl, 0, 537)
    state = ctrl.snapshot()
    for value in state.values():
        assert isinstance(value, np.ndarray | float | int | bool)
    first = run(ctrl, 537, 400)
    ctrl.restore(state)
    assert ctrl.step_count == 537
    second = run(ctrl, 537, 400)
    assert_bitwise_equal(first, second)
    # into a fresh instance, too
    other = AdaptiveSuspensionController(params, H)
    other.restore(state)
    assert_bitwise_equal(first, run(other, 537, 400))


def test_snapshot_contains_every_internal_quantity():
    ctrl = AdaptiveSuspensionController(ControllerParameters(), H)
    run(ctrl, 0, 10)
    state = ctrl.snapshot()
    expected = {"step", "step_size", "n_rules", "U", "r_f", "Ntilde_f", "S_f", "Udot_f", "e1",
                "S", "Sdot", "e_u", "U_tau", "r", "Ntilde", "V", "Udot", "Udot_applied",
                "saturated", "Phi_f", "Phi", "H", "G", "V_energy", "W_hat", "O", "O_norm",
                "lambda_min_H", "U_history", "U_history_head",
                "B", "scale", "O_B", "O_scale",  # the estimator's scaled H (adaptation.py)
                "W_hat_increments", "W_hat_updates"}  # its Adams-Bashforth history
    assert set(state) == expected
    assert state["H"].shape == (64, 64) and state["U_history"].shape == (42,)
    state["W_hat"][:] = 99.0  # a copy, not a view
    assert not np.any(ctrl.W_hat == 99.0)


def test_taking_the_state_changes_nothing():
    """H is kept scaled inside the estimator; reading the state must not fold the scale
    in (that would round): a run that takes its state every step stays bitwise equal."""
    plain, observed = (AdaptiveSuspensionController(ControllerParameters(L=1.0), H)
                       for _ in range(2))
    for k in range(400):
        x = (0.02 * math.sin(0.05 * k), 0.1 * math.cos(0.05 * k), math.sin(0.3 * k))
        plain.step(*x, H)
        observed.step(*x, H)
        state = observed.snapshot()
        assert observed.U == plain.U, k
    np.testing.assert_array_equal(observed.estimator.H, plain.estimator.H)
    np.testing.assert_array_equal(state["H"], plain.estimator.H)
    assert state["scale"] < 1.0  # the scaled representation is in use


def test_restore_rejects_foreign_states():
    ctrl = AdaptiveSuspensionController(ControllerParameters(), H)
    with pytest.raises(ValueError, match="step size"):
        ctrl.restore(AdaptiveSuspensionController(ControllerParameters(),
                                                          2e-3).snapshot())
    small = ControllerParameters(fls_centres=((-1, 1),) * 3)
    with pytest.raises(ValueError, match="rules"):
        ctrl.restore(AdaptiveSuspensionController(small, H).snapshot())


def test_reset_equals_a_fresh_instance():
    params = ControllerParameters(fls_width=0.1)
    ctrl = AdaptiveSuspensionController(params, H)
    run(ctrl, 0, 300)
    ctrl.reset()
    assert ctrl.step_count == 0 and ctrl.time == 0.0 and ctrl.U == 0.0
    fresh = AdaptiveSuspensionController(params, H)
    for key, value in fresh.snapshot().items():
        np.testing.assert_array_equal(ctrl.snapshot()[key], value, err_msg=key)
    assert_bitwise_equal(run(ctrl, 0, 200), run(fresh, 0, 200))


@pytest.mark.parametrize("tau, h", [(0.04, 1e-3), (0.0025, 1e-3), (0.0, 1e-3), (0.003, 4e-4)])
def test_delay_compensator_uses_the_own_output_history(tau, h):
    """e_u = (U(t_k) - U(t_k - tau)) / m_s (14), U linear between samples, U(t < 0) = 0."""
    m_s = 450.0
    ctrl = AdaptiveSuspensionController(ControllerParameters(tau_nominal=tau,
                                                             m_s_nominal=m_s), h)
    outputs = [0.0]  # U(t_0) = 0
    for k in range(150):
        ctrl.step(*measurements(k, h))
        t_delayed = k * h - tau
        U_delayed = np.interp(t_delayed, h * np.arange(len(outputs)), outputs, left=0.0)
        np.testing.assert_allclose(ctrl.e_u, (outputs[k] - U_delayed) / m_s, rtol=1e-12,
                                   atol=1e-12 * abs(outputs[k]) / m_s + 1e-300)
        outputs.append(ctrl.U)
    assert max(abs(v) for v in outputs) > 1.0  # the history was not trivially zero


def test_without_compensation_e_u_is_zero():
    ctrl = AdaptiveSuspensionController(ControllerParameters(delay_compensation=False), H)
    for k in range(100):
        ctrl.step(*measurements(k))
        assert ctrl.e_u == 0.0
        x1, x2, x2dot = measurements(k)
        p = ctrl.params
        np.testing.assert_allclose(ctrl.r, p.K * x2 + x2dot + p.Lambda * (p.K * x1 + x2),
                                   rtol=1e-13)


@pytest.mark.parametrize("integrator", ["ab2", "euler"])
def test_output_is_the_integral_of_24(integrator):
    """Udot = -m_s (W_hat^T Phi + (k_s + 1) r), and U(t_{k+1}) = U(t_k) + h Udot_k (Euler)
    or U(t_k) + h (3/2 Udot_k - 1/2 Udot_k-1) (Adams-Bashforth, an Euler step from t_0);
    the slope integrated is Udot_applied."""
    params = ControllerParameters(fls_width=0.1, integrator=integrator)
    ctrl = AdaptiveSuspensionController(params, H)
    previous = None
    for k in range(200):
        U, W_hat = ctrl.U, ctrl.W_hat.copy()
        ctrl.step(*measurements(k))
        Udot = -params.m_s_nominal * (W_hat @ ctrl.Phi + (params.k_s + 1) * ctrl.r)
        np.testing.assert_allclose(ctrl.Udot, Udot, rtol=1e-12)
        slope = Udot if integrator == "euler" or previous is None else 1.5 * Udot - 0.5 * previous
        np.testing.assert_allclose(ctrl.U, U + H * slope, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(ctrl.Udot_applied, slope, rtol=1e-12)
        assert ctrl.time == pytest.approx((k + 1) * H, rel=1e-15)
        previous = Udot


def test_step_size_must_match_and_measurements_must_be_finite():
    ctrl = AdaptiveSuspensionController(ControllerParameters(), H)
    ctrl.step(0.0, 0.0, 0.0, step_size=0.0009999999999994458)  # fmpy's 1 ms: accepted
    before = ctrl.snapshot()
    with pytest.raises(ValueError, match="differs from the fixed step size"):
        ctrl.step(0.0, 0.0, 0.0, step_size=2e-3)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ControllerStepError, match="finite"):
            ctrl.step(0.01, bad, 0.0)
    after = ctrl.snapshot()
    for key in before:
        np.testing.assert_array_equal(after[key], before[key], err_msg=key)


def test_divergence_is_reported():
    ctrl = AdaptiveSuspensionController(ControllerParameters(law="frozen"), H)
    with pytest.raises(ControllerDivergenceError, match="non-finite"):
        ctrl.step(0.0, 0.0, 1e305)


@pytest.mark.parametrize("integrator", ["ab2", "euler"])
def test_saturation_with_anti_windup(integrator):
    U_max = 50.0
    ctrl = AdaptiveSuspensionController(ControllerParameters(
        U_max=U_max, law="frozen", delay_compensation=False, integrator=integrator), H)
    for _ in range(100):  # r > 0 drives U negative until the limit (6 N a step)
        ctrl.step(0.001, 0.0, 0.0)
        assert abs(ctrl.U) <= U_max
    assert ctrl.U == -U_max and ctrl.saturated and ctrl.Udot_applied == 0.0
    pushing = ctrl.Udot
    ctrl.step(-0.001, 0.0, 0.0)  # reversed error: leaves the limit in the very next step
    assert not ctrl.saturated
    slope = ctrl.Udot if integrator == "euler" else 1.5 * ctrl.Udot - 0.5 * pushing
    np.testing.assert_allclose(ctrl.U, -U_max + H * slope, rtol=1e-12)
    assert -U_max < ctrl.U < U_max


def test_replay_records_what_the_controller_reports():
    params = ControllerParameters(fls_width=0.2)
    samples = np.array([measurements(k) for k in range(300)])
    trace = replay(AdaptiveSuspensionController(params, H), *samples.T)
    assert trace.success and set(trace.signals) == set(TRACE_SIGNALS)
    np.testing.assert_allclose(trace["time"], H * np.arange(1, 301), rtol=1e-15)
    direct = AdaptiveSuspensionController(params, H)
    for k, row in enumerate(samples):
        direct.step(*row)
        assert trace["U"][k] == direct.U and trace["W_norm"][k] == direct.W_norm
    samples[200, 1] = math.nan
    broken = replay(AdaptiveSuspensionController(params, H), *samples.T)
    assert not broken.success and broken.time.size == 200 and "Step 200" in broken.message


def test_cost_per_step():
    ctrl = AdaptiveSuspensionController(ControllerParameters(), H)
    run(ctrl, 0, 1000)
    k = [1000]

    def one_step():
        ctrl.step(*measurements(k[0]))
        k[0] += 1

    per_call = min(timeit.repeat(one_step, number=2000, repeat=5)) / 2000
    measure_only = min(timeit.repeat(lambda: measurements(k[0]), number=2000, repeat=5)) / 2000
    print(f"\ncontroller step, 64 rules: {1e6 * (per_call - measure_only):.1f} us")
    assert per_call < 1e-3  # generous: catches accidental O(n^3) work per step


def test_diagnostics_are_the_properties_of_the_last_step():
    ctrl = AdaptiveSuspensionController(ControllerParameters(), H)
    run(ctrl, 0, 50)
    est = ctrl.estimator
    assert ctrl.diagnostics() == (ctrl.U, ctrl.Udot, ctrl.S, ctrl.r, ctrl.e_u, ctrl.V,
                                  est.W_norm, est.O_norm, est.lambda_min_H)
    assert ctrl.diagnostics()[6] == math.sqrt(float(np.dot(ctrl.W_hat, ctrl.W_hat)))
