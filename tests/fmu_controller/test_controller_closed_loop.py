"""Closed loop with the paper's quarter car (56): regulation, delay compensation, and the
consistency of the regression target V (28) with the true lumped dynamics (17)."""

import math

import numpy as np
import pytest

from fmu_controller import AdaptiveSuspensionController, ControllerParameters
from fmu_controller.filters import lowpass_coefficients

# Section IV: m_s, m_u [kg], b_s [N s/m], k_s, k_sn, k_t [N/m], b_t [N s/m]
M_S, M_U, B_S, K_S, K_SN, K_T, B_T = 600.0, 60.0, 2500.0, 18000.0, 1000.0, 200000.0, 1000.0
SUBSTEPS = 4  # RK4 substeps per controller step


def accelerations(x, u, zr, zr_dot):
    x1, x2, x3, x4 = x
    stroke = x1 - x3
    suspension = B_S * (x2 - x4) + K_S * stroke + K_SN * stroke**3
    tyre = K_T * (x3 - zr) + B_T * (x4 - zr_dot)
    return (-suspension + u) / M_S, (suspension - tyre - u) / M_U


def derivative(x, u, road):
    a2, a4 = accelerations(x, u, *road)
    return (x[1], a2, x[3], a4)


def lumped_dynamics(x, u, road):
    """F = (-dFd/dt - dFs/dt) / m_s of (16)-(17), from the plant state."""
    x1, x2, x3, x4 = x
    a2, a4 = accelerations(x, u, *road)
    Fd_dot = B_S * (a2 - a4)
    Fs_dot = (K_S + 3 * K_SN * (x1 - x3) ** 2) * (x2 - x4)
    return (-Fd_dot - Fs_dot) / M_S


def rk4(x, u, t, h, road_at):
    dt = h / SUBSTEPS
    for i in range(SUBSTEPS):
        s = t + i * dt
        k1 = derivative(x, u, road_at(s))
        k2 = derivative([a + dt / 2 * b for a, b in zip(x, k1)], u, road_at(s + dt / 2))
        k3 = derivative([a + dt / 2 * b for a, b in zip(x, k2)], u, road_at(s + dt / 2))
        k4 = derivative([a + dt * b for a, b in zip(x, k3)], u, road_at(s + dt))
        x = [a + dt / 6 * (p + 2 * q + 2 * r + w) for a, p, q, r, w in zip(x, k1, k2, k3, k4)]
    return x


def flat_road(t):
    return 0.0, 0.0


def wavy_road(t):
    w = 2 * math.pi * 1.5
    return 0.02 * math.sin(w * t), 0.02 * w * math.cos(w * t)


def simulate(ctrl, duration, delay, road_at=flat_road, x0=(0.06, 0.0, 0.0, 0.0)):
    """The force U(t_j) leaves the controller at t_j and acts on the plant over
    [t_j + delay, t_j + delay + h); x2dot at t_k is the acceleration under the force acting
    from t_k, so the controller's tau_nominal must equal ``delay``."""
    h = ctrl.step_size
    delay_steps = round(delay / h)
    x, outputs = list(x0), [ctrl.U]
    log = {"x1": [], "V": [], "F": []}
    for k in range(round(duration / h)):
        t = k * h
        u = outputs[k - delay_steps] if k >= delay_steps else 0.0
        road = road_at(t)
        x2dot, _ = accelerations(x, u, *road)
        outputs.append(ctrl.step(x[0], x[1], x2dot))
        log["x1"].append(x[0])
        log["V"].append(ctrl.V)
        log["F"].append(lumped_dynamics(x, u, road))
        x = rk4(x, u, t, h, road_at)
        if abs(x[0]) > 10.0:
            break
    return {key: np.array(value) for key, value in log.items()}


def test_regulates_the_paper_initial_condition_with_40_ms_delay():
    """x1(0) = 0.06 m, tau = 40 ms, section IV gains: x1 -> a small set around zero."""
    h = 1e-3
    ctrl = AdaptiveSuspensionController(ControllerParameters(), h)
    x1 = simulate(ctrl, 5.0, 0.04)["x1"]
    late = np.abs(x1[round(4.0 / h):]).max()
    print(f"\ncompensated, tau = 40 ms: max|x1| on [1, 5] s = "
          f"{np.abs(x1[round(1 / h):]).max():.3g} m, on [4, 5] s = {late:.3g} m")
    assert np.abs(x1[round(1.0 / h):]).max() < 0.01
    assert late < 1e-3


@pytest.mark.parametrize("delay", [0.02, 0.04])
def test_without_compensation_the_delay_destabilises(delay):
    """Figs 9-10: e_u = 0 loses the regulation as the delay grows (measured here: bounded
    at 10 ms, divergent from 20 ms on)."""
    h = 1e-3
    compensated = simulate(AdaptiveSuspensionController(
        ControllerParameters(tau_nominal=delay), h), 3.0, delay)["x1"]
    uncompensated = simulate(AdaptiveSuspensionController(
        ControllerParameters(tau_nominal=delay, delay_compensation=False), h), 3.0,
        delay)["x1"]
    worst_with = np.abs(compensated[round(1 / h):]).max()
    # the simulation stops once |x1| > 10 m, possibly before 1 s
    worst_without = np.abs(uncompensated[min(round(1 / h), uncompensated.size - 1):]).max()
    print(f"\ntau = {delay * 1e3:.0f} ms: max|x1| after 1 s with e_u {worst_with:.3g} m, "
          f"without {worst_without:.3g} m (simulated {uncompensated.size * h:.2f} s)")
    assert worst_with < 0.01 and worst_without > 0.1  # 0.1 m: worse than the initial 0.06 m


@pytest.mark.parametrize("hold, h, bound", [("foh", 1e-3, 0.08), ("foh", 2.5e-4, 0.03),
                                            ("zoh", 1e-3, None)])
def test_regression_target_reproduces_the_filtered_lumped_dynamics(hold, h, bound):
    """V (28) = W^T Phi_f + eps_f, i.e. the kappa-filtered F of (17). Compare V with the
    true F of the simulated plant, filtered by the same exact filter. "foh" matches within a
    few percent and converges as h shrinks; "zoh" is off by about half (see filters.py)."""
    params = ControllerParameters(law="frozen", filter_hold=hold)
    ctrl = AdaptiveSuspensionController(params, h)
    log = simulate(ctrl, 3.0, 0.04, road_at=wavy_road)
    filt = lowpass_coefficients(params.kappa, h, "foh")
    F_f = np.zeros_like(log["F"])
    for k in range(1, F_f.size):
        F_f[k] = filt.advance(F_f[k - 1], log["F"][k], log["F"][k - 1])
    settled = slice(round(0.5 / h), None)
    rms = math.sqrt(np.mean(F_f[settled] ** 2))
    relative = math.sqrt(np.mean((log["V"][settled] - F_f[settled]) ** 2)) / rms
    print(f"\n{hold}, h = {h * 1e3:g} ms: rms(V - F_f) / rms(F_f) = {relative:.3g}")
    if bound is None:
        assert relative > 0.3
    else:
        assert relative < bound
