"""The discretisation judged against the independent continuous-time loop
(``tests/support/continuous_loop.py``: the paper's plant and controller as delay
differential equations, solve_ivp DOP853 with tight tolerances).

Measured (run with ``-s``): the co-simulation converges to the continuous loop at second
order; at 1 ms the second-order scheme (the force as a line, ``integrator = "ab2"``) is more
accurate than the first-order one, and than Euler with the line alone, for every adaptive
law.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from support.continuous_loop import simulate

from cosim.engine.controllers import make_controller
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.engine.plain_loop import run_plain
from cosim.roads import BumpRoad
from fmu_controller.core import AdaptiveSuspensionController
from fmu_controller.parameters import ADAPTIVE_LAWS, ControllerParameters

pytestmark = pytest.mark.integration

DELAY = 0.04
SIGNALS = ("body_displacement", "body_acceleration", "actuator_force")
#: Static load (m_s + m_u) g of the paper's quarter car [N], for the tire-load ratio (5).
STATIC_LOAD = 660.0 * 9.80665
#: The additional FLS set-up of the reproduction, where the laws differ (8 rules).
PE_SETUP = dict(fls_centres=((-1.0, 1.0),) * 3, fls_width=1.0,
                fls_input_scaling=(500.0, 25.0, 1.0), Gamma=80.0, L=0.06)
#: (integrator, force interpolation) of the schemes compared.
SCHEMES = {"second order": ("ab2", "linear"), "Euler with the line": ("euler", "linear"),
           "first order": ("euler", "hold")}


@functools.cache
def reference(stop_time: float, law: str = "ft", pe: bool = False, compensation: bool = True,
              delay: float = DELAY):
    params = ControllerParameters(tau_nominal=delay, law=law, delay_compensation=compensation,
                                  **(PE_SETUP if pe else {}))
    return simulate(params, delay=delay, stop_time=stop_time, sample_step=2.5e-4)


def headline(signals) -> dict:
    """The sampling study's headline metrics from samples (the master's definitions)."""
    def rms(name):
        return math.sqrt(np.mean(np.asarray(signals[name]) ** 2))
    return {"x1 RMS": rms("body_displacement"), "force RMS": rms("actuator_force"),
            "acceleration RMS": rms("body_acceleration"),
            "tire-load ratio peak": np.max(np.abs(signals["tire_force"])) / STATIC_LOAD,
            "stroke peak": np.max(np.abs(signals["suspension_stroke"]))}


def _against(signals, ref, step):
    """Signal errors (max |y - y_ref| / max |y_ref|) and metric errors (relative, against the
    reference sampled at the same step) of a run with samples every ``step``."""
    every = round(step / 2.5e-4)
    sampled = {k: v[::every] for k, v in ref.signals.items()}
    n = min(len(signals["time"]), len(sampled["body_displacement"]))
    errors = {s: np.max(np.abs(signals[s][:n] - sampled[s][:n])) / np.max(np.abs(sampled[s]))
              for s in SIGNALS}
    mine, theirs = headline(signals), headline(sampled)
    metrics = {k: mine[k] / theirs[k] - 1.0 for k in mine}
    return errors, metrics


def test_the_co_simulation_converges_to_the_continuous_loop(fmus):
    """Bump, ft, tau = 40 ms, 3 s, through the master and both FMUs: the errors against the
    continuous loop fall by about 4 per halving of h, and at 1 ms they are far below the
    first-order scheme's."""
    ref = reference(3.0)
    errors = {}
    for h, interpolation, parameters in ((1e-3, "linear", {}), (5e-4, "linear", {}),
                                         (2.5e-4, "linear", {}),
                                         (1e-3, "hold", {"integrator": "euler"})):
        controller = make_controller("ft", fmus["SuspensionController"], DELAY, parameters)
        result = run(fmus["QuarterCarPlant"], Experiment(road=BumpRoad(), stop_time=3.0, step=h,
                                                        delay=DELAY),
                     controller=controller, controller_outputs=[],
                     force_interpolation=interpolation)
        assert result.success
        signals = {"time": result.time, **result.signals}
        errors[(h, interpolation)] = _against(signals, ref, h)[0]
    print()
    for key, e in errors.items():
        print(f"h = {key[0] * 1e3:g} ms, force {key[1]}: " + ", ".join(
            f"{s} {v:.3g}" for s, v in e.items()))
    for s in SIGNALS:
        second = [errors[(h, "linear")][s] for h in (1e-3, 5e-4, 2.5e-4)]
        assert all(3.2 < a / b < 5.5 for a, b in zip(second, second[1:])), (s, second)
        assert errors[(1e-3, "hold")][s] > 10 * second[0], s


@pytest.mark.parametrize("law,pe,compensation,delay", [
    *((law, True, True, DELAY) for law in ADAPTIVE_LAWS),
    ("ft", False, True, DELAY), ("ft", True, False, 0.01)])
def test_at_1_ms_the_second_order_scheme_is_the_most_accurate(law, pe, compensation, delay):
    """Every law (in the persistently exciting FLS set-up, where the laws differ; the paper's
    FLS with ft; without compensation at 10 ms), bump, 3 s, the cores' loop (equal to the
    co-simulation to round-off): against the continuous loop, the second-order scheme has
    the smallest error in x1, dx2/dt and U and in the worst of the headline metrics."""
    ref = reference(3.0, law, pe, compensation, delay)
    experiment = Experiment(road=BumpRoad(), stop_time=3.0, step=1e-3, delay=delay)
    params = ControllerParameters(tau_nominal=delay, law=law, delay_compensation=compensation,
                                  **(PE_SETUP if pe else {}))
    found = {}
    for label, (integrator, interpolation) in SCHEMES.items():
        signals = run_plain(experiment, params.replace(integrator=integrator),
                            force_interpolation=interpolation)
        found[label] = _against(signals, ref, 1e-3)
    print(f"\n{law}{' (PE set-up)' if pe else ''}{'' if compensation else ', e_u = 0'}, "
          f"tau = {delay * 1e3:g} ms, h = 1 ms, against the continuous loop:")
    for label, (errors, metrics) in found.items():
        print(f"  {label:20s} signals: " + ", ".join(f"{s} {v:.2e}" for s, v in errors.items())
              + "; metrics: " + ", ".join(f"{k} {100 * v:+.3f} %" for k, v in metrics.items()))
    best, others = found["second order"], [found[k] for k in SCHEMES if k != "second order"]
    for errors, metrics in others:
        for s in SIGNALS:
            assert best[0][s] < errors[s], s
        assert (max(abs(v) for v in best[1].values())
                < max(abs(v) for v in metrics.values()))


#: The parts of the scheme switched on one after the other: force line, Adams-Bashforth
#: for U (23), for W_hat (31), midpoint rule for H and G (28).
PARTS = (("first order", "hold", False, "euler", False),
         ("+ force as a line", "linear", False, "euler", False),
         ("+ AB2 for U", "linear", True, "euler", False),
         ("+ AB2 for W_hat", "linear", True, "ab2", False),
         ("+ midpoint H, G (default)", "linear", True, "ab2", True))


@pytest.mark.parametrize("pe", [False, True])
def test_each_part_of_the_scheme_against_the_continuous_loop(pe):
    """The analysis behind the scheme, part by part (ft, bump, 3 s, h = 1 ms; the parts are
    switched through the controller's private flags, which the "integrator" parameter sets
    together): the held force and Euler's U are the large first-order errors (with the
    paper's FLS the weights hardly act); in the persistently exciting set-up the weights'
    integrator and H, G matter for x1 too (either alone is not enough). All parts on is
    the most accurate."""
    ref = reference(3.0, "ft", pe)
    experiment = Experiment(road=BumpRoad(), stop_time=3.0, step=1e-3, delay=DELAY)
    params = ControllerParameters(tau_nominal=DELAY, **(PE_SETUP if pe else {}))
    errors = {}
    original = AdaptiveSuspensionController.__init__

    for label, interpolation, U_ab2, W_integrator, midpoint in PARTS:
        def patched(self, *args, _U=U_ab2, _W=W_integrator, _mid=midpoint, **kwargs):
            original(self, *args, **kwargs)
            self._ab2, self._midpoint = _U, _mid
            self.estimator.integrator = _W

        try:
            AdaptiveSuspensionController.__init__ = patched
            signals = run_plain(experiment, params, force_interpolation=interpolation)
        finally:
            AdaptiveSuspensionController.__init__ = original
        errors[label] = _against(signals, ref, 1e-3)[0]
    print(f"\n{'PE set-up' if pe else 'paper FLS'}, ft, h = 1 ms, against the continuous loop:")
    for label, e in errors.items():
        print(f"  {label:27s} " + ", ".join(f"{s} {v:.2e}" for s, v in e.items()))
    first, line, U_ab2 = (errors[p[0]] for p in PARTS[:3])
    default = errors[PARTS[-1][0]]
    for s in ("body_acceleration", "actuator_force"):
        assert line[s] < first[s] / 3 and U_ab2[s] < line[s] / 3, s
    for s in SIGNALS:  # the most accurate, up to 5 % where the weights hardly act
        assert default[s] <= 1.05 * min(e[s] for e in errors.values()), s
    if pe:  # there the weights' integrator and H, G take a third off the x1 error
        assert default["body_displacement"] < 0.75 * U_ab2["body_displacement"]
