"""Back to back: the C controller core (fmu_controller/native) against the Python reference.

The Python side is the slave ``SuspensionController`` driven directly (no FMI): its parsing
of the text parameters, its compensator delay ``tau_nominal + coupling_delay_steps h``, its
U_max convention (0 = off) and the core it builds at the first step. Both get the same
parameters (drawn inside their ranges) and the same measurements, and every output is
compared after every step.

Tolerance. The C does the same IEEE operations as the Python in the same order where the
Python does them one by one (the scalar signals, the filters, the FLS factors, the rank-one
update of H and G), and those agree bitwise. The dot products and matrix-vector products
of W_hat^T Phi, O = H W_hat - G, H O, |W_hat| and the four-term update of W_hat are
numpy/BLAS reductions in the Python, which sum in another order (SIMD lanes, FMA), so each
differs by about 1e-16 relative to the sizes of its terms, and the loop carries those
differences on: U feeds back through e_u (14), W_hat through (24) and (31). Over a few
hundred steps they stay far below

    |c - py| <= 1e-9 * max(1, peak |py| of that output over the run),

which is the bound of issue 21 for the closed loop. lambda_min(H) is compared absolutely:
with the paper's FLS the regressor is not persistently exciting and lambda_min(H) is
round-off near 0, whose sign and size depend on the eigenvalue method (LAPACK's dsyevd
against the core's tridiagonal reduction and bisection). Both are backward stable, so they
agree to a small multiple of n eps |H|, and |H| <= 1/ell because Phi_f is a convex
combination (sum 1, entries in [0, 1]); the bound is 1e-12 * max(1, 1/ell) plus the
relative bound above.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import ctl_core

from fmu_controller.suspension_controller_slave import _OUTPUTS, _PARAMETERS

RELATIVE_BOUND = 1e-9
LAMBDA_ABSOLUTE = 1e-12
LAMBDA_INDEX = 8

#: FLS configurations: (fls_inputs, fls_centres, fls_width, fls_input_scaling).
FLS_CONFIGURATIONS = (
    ("x1,x2,x2dot", "-4,-3,3,4", 80.0, "1,1,1"),               # the paper's, 64 rules
    ("S,Sdot", "-1,0,1;-2,2", 1.5, "10,1"),                    # per-input lists, 6 rules
    ("x2dot", "-3,-1,1,3", 2.0, "0.5"),                        # one input, 4 rules
    ("x1,x2,x2dot,S,Sdot", "-1,1", 1.0, "20,2,0.2,2,0.2"),     # all signals, 32 rules
    ("x2, x1", "-2,-1,0,1,2; 0.5,-0.5,0.5", 0.7, "3"),         # a repeated centre, 15 rules
    ("x1,x2,x2dot", "-2,-1,0,1,2", 1.0, "30,3,0.3"),           # 125 rules: W_hat[1..64] shown
)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return ctl_core.library(tmp_path_factory)


@st.composite
def parameter_sets(draw):
    """Variable-table parameter values inside their ranges, and a step size."""
    h = draw(st.sampled_from((5e-4, 1e-3, 2e-3)))
    inputs, centres, width, scaling = draw(st.sampled_from(FLS_CONFIGURATIONS))
    n_rules = math.prod(len([c for c in part.split(",") if c.strip()])
                        for part in centres.split(";"))
    if ";" not in centres:
        n_rules = n_rules ** len(inputs.split(","))
    W_max = draw(st.one_of(st.just(math.inf), st.floats(10.0, 5000.0)))
    W_bound = min(W_max / math.sqrt(n_rules), 50.0)
    tau = draw(st.one_of(st.integers(0, 60).map(lambda n: n * h), st.floats(0.0, 0.06)))
    values = {
        "K": draw(st.floats(1.0, 30.0)), "Lambda": draw(st.floats(1.0, 30.0)),
        "k_s": draw(st.floats(5.0, 300.0)), "kappa": draw(st.floats(2e-4, 0.01)),
        "ell": draw(st.floats(0.2, 5.0)), "Gamma": draw(st.floats(0.0, 100.0)),
        "L": draw(st.floats(0.0, 0.1)), "m_s_nominal": draw(st.floats(200.0, 1000.0)),
        "tau_nominal": tau, "coupling_delay_steps": draw(st.integers(0, 2)),
        "law": draw(st.sampled_from(("ft", "emod", "sigma", "gradient", "frozen"))),
        "delay_compensation": draw(st.booleans()),
        "nu": draw(st.floats(0.0, 0.01)), "sigma_m": draw(st.floats(0.0, 0.01)),
        "fls_inputs": inputs, "fls_centres": centres, "fls_width": width,
        "fls_input_scaling": scaling,
        "W_hat_initial": draw(st.floats(-0.9, 0.9)) * W_bound, "W_max": W_max,
        "O_epsilon": 10.0 ** draw(st.floats(-9.0, -3.0)),
        "U_max": draw(st.one_of(st.just(0.0), st.floats(20.0, 3000.0))),
        "pe_check_interval": draw(st.floats(1e-3, 0.05)),
        "filter_hold": draw(st.sampled_from(("foh", "zoh"))),
        "integrator": draw(st.sampled_from(("ab2", "euler"))),
    }
    return values, h


def measurements(seed: int, steps: int, h: float) -> np.ndarray:
    """(steps, 3) sensor samples x1, x2, x2dot: three random sinusoids with their exact
    derivatives, plus white noise on each."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * h
    amplitude = rng.uniform(1e-3, 0.08, 3)
    omega = 2 * np.pi * rng.uniform(0.5, 15.0, 3)
    phase = rng.uniform(0, 2 * np.pi, 3)
    arg = np.outer(t, omega) + phase
    x = np.stack([(amplitude * np.sin(arg)).sum(1), (amplitude * omega * np.cos(arg)).sum(1),
                  -(amplitude * omega**2 * np.sin(arg)).sum(1)], axis=1)
    noise = rng.uniform(0.0, 0.05) * np.abs(x).max(0)
    return x + noise * rng.standard_normal(x.shape)


def run_both(lib, values: dict, h: float, x: np.ndarray):
    """Step both cores over x; the outputs of both before the first and after every step,
    and the step at which both reported a divergence (None if none)."""
    c, py = ctl_core.CCore(lib, values), ctl_core.PyCore(values)
    rows_c, rows_py = [c.outputs()], [py.outputs()]
    diverged = None
    for k, (x1, x2, x2dot) in enumerate(x):
        status, ok = c.step(x1, x2, x2dot, h), py.step(x1, x2, x2dot, h)
        assert status == (ctl_core.OK if ok else ctl_core.DISCARD), (k, c.message())
        rows_c.append(c.outputs())
        rows_py.append(py.outputs())
        if not ok:  # the state is no longer meaningful in either: stop comparing here
            diverged = k
            break
    c.close()
    return np.array(rows_c), np.array(rows_py), diverged


def assert_within_bound(out_c: np.ndarray, out_py: np.ndarray, ell: float) -> None:
    peak = np.maximum(1.0, np.abs(out_py).max(axis=0))
    bound = RELATIVE_BOUND * peak
    bound[LAMBDA_INDEX] += LAMBDA_ABSOLUTE * max(1.0, 1.0 / ell)
    excess = np.abs(out_c - out_py) - bound
    step, column = np.unravel_index(np.argmax(excess), excess.shape)
    assert excess.max() <= 0.0, (
        f"{_OUTPUTS[column].name} "
        f"differs at row {step}: C {out_c[step, column]!r}, Python {out_py[step, column]!r}, "
        f"bound {bound[column]!r}")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=parameter_sets(), seed=st.integers(0, 2**32 - 1), steps=st.integers(150, 400))
def test_every_output_matches_python_at_every_step(lib, case, seed, steps):
    values, h = case
    out_c, out_py, _ = run_both(lib, values, h, measurements(seed, steps, h))
    assert out_c.shape == out_py.shape == (len(out_py), ctl_core.N_OUTPUTS)
    assert_within_bound(out_c, out_py, values["ell"])


@pytest.mark.parametrize("integrator", ["ab2", "euler"])
@pytest.mark.parametrize("compensation", [True, False])
@pytest.mark.parametrize("law", ["ft", "emod", "sigma", "gradient", "frozen"])
def test_every_law_with_and_without_compensation_matches(lib, law, compensation, integrator):
    """Each law, delay compensation on and off, both integrators, on the same run (the
    draws above cover them at random; this covers each for sure)."""
    values = {"law": law, "delay_compensation": compensation, "integrator": integrator,
              "U_max": 800.0 if integrator == "ab2" else 0.0, "pe_check_interval": 0.01,
              "filter_hold": "zoh" if compensation and integrator == "euler" else "foh",
              "W_hat_initial": 1.0 if law == "frozen" else 0.0}
    out_c, out_py, diverged = run_both(lib, values, 1e-3, measurements(11, 500, 1e-3) * 2.0)
    assert diverged is None
    assert np.ptp(out_py[:, 9]) > 0.0 or law == "frozen"  # the weights moved
    assert_within_bound(out_c, out_py, 1.0)


def test_the_paper_configuration_runs_long_and_saturates(lib):
    """The default parameters over 3000 steps with a force limit that clips: the force
    command stays at +-U_max for a while in both, and every output is within the bound."""
    values = {"U_max": 400.0}
    x = measurements(7, 3000, 1e-3) * 3.0
    out_c, out_py, diverged = run_both(lib, values, 1e-3, x)
    assert diverged is None
    assert (np.abs(out_py[:, 0]) == 400.0).sum() > 100  # the limit was active
    assert_within_bound(out_c, out_py, 1.0)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_divergence_is_discarded_by_both_with_outputs_held(lib):
    """A measurement so large that U overflows: both discard the same step and hold."""
    x = np.array([[0.01, 0.1, 1.0]] * 20 + [[1e300, 1e300, 1e300]])
    out_c, out_py, diverged = run_both(lib, {}, 1e-3, x)
    assert diverged == 20
    np.testing.assert_array_equal(out_c[-1], out_c[-2])  # held
    np.testing.assert_array_equal(out_py[-1], out_py[-2])
    assert_within_bound(out_c, out_py, 1.0)


def test_non_finite_input_is_discarded_and_changes_nothing(lib):
    c = ctl_core.CCore(lib, {})
    for k in range(5):
        assert c.step(0.01 * k, 0.1, 1.0, 1e-3) == ctl_core.OK
    before, outputs = c.save(), c.outputs()
    for bad in (math.nan, math.inf, -math.inf):
        assert c.step(0.0, bad, 0.0, 1e-3) == ctl_core.DISCARD
        assert "non-finite sensor input" in c.message().lower()
        assert c.save() == before
        np.testing.assert_array_equal(c.outputs(), outputs)


def test_another_step_size_is_an_error_and_changes_nothing(lib):
    c = ctl_core.CCore(lib, {})
    assert c.step(0.01, 0.1, 1.0, 1e-3) == ctl_core.OK
    assert c.step(0.01, 0.1, 1.0, 1e-3 * (1 + 1e-12)) == ctl_core.OK  # within 1e-9
    before = c.save()
    for bad in (2e-3, 0.0, -1e-3, math.nan, math.inf):
        assert c.step(0.01, 0.1, 1.0, bad) == ctl_core.ERROR
        assert "step size" in c.message()
        assert c.save() == before


def test_params_struct_is_the_variable_table(lib):
    """CtlParams has one field per parameter of the slave's table, in its order and of
    its type, and ctl_params_default gives the table's start values."""
    kinds = {"Real": "double", "Integer": "int", "Boolean": "int", "String": "char"}
    assert [(kinds[v.type], v.name) for v in _PARAMETERS] == ctl_core.params_fields()
    fields = [lib.ctl_param_field(i).contents for i in range(len(_PARAMETERS))]
    assert not lib.ctl_param_field(len(_PARAMETERS))  # NULL past the end
    types = ("Real", "Integer", "Boolean", "String")
    assert [(f.name.decode(), types[f.type]) for f in fields] == [
        (v.name, v.type) for v in _PARAMETERS]
    assert [f.offset for f in fields] == [getattr(ctl_core.CtlParams, v.name).offset
                                         for v in _PARAMETERS]
    assert ctl_core.header_constant("CTL_N_PARAMS") == len(_PARAMETERS)
    p = ctl_core.c_params(lib, {})
    for v in _PARAMETERS:
        value = getattr(p, v.name)
        expected = v.start.encode() if v.type == "String" else v.start
        assert value == expected, v.name


def test_output_order_is_the_variable_table(lib):
    names = [lib.ctl_output_name(i).decode() for i in range(ctl_core.N_OUTPUTS)]
    assert names == [v.name for v in _OUTPUTS]
    assert lib.ctl_output_name(ctl_core.N_OUTPUTS) is None
