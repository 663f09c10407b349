"""ControllerParameters.validate(): one full-sentence message per problem."""

import math

import pytest

from fmu_controller import (
    AdaptiveSuspensionController,
    ControllerConfigurationError,
    ControllerParameters,
)


def test_paper_defaults():
    p = ControllerParameters()
    assert (p.K, p.Lambda, p.k_s, p.kappa, p.ell, p.Gamma, p.L) == (10, 10, 100, 0.001, 1, 30,
                                                                     0.01)
    assert (p.m_s_nominal, p.tau_nominal, p.fls_width, p.n_rules) == (600, 0.04, 80, 64)
    assert p.fls_centres == ((-4, -3, 3, 4),) * 3
    assert p.law == "ft" and p.delay_compensation is True and p.U_max == math.inf
    assert p.validate() == []
    assert p.check() is p


BAD_VALUES = [
    ("kappa", 0.0, "> 0"),
    ("kappa", -0.001, "> 0"),
    ("ell", 0.0, "> 0"),
    ("ell", -1.0, "> 0"),
    ("K", -10.0, "> 0"),
    ("Lambda", -1.0, "> 0"),
    ("k_s", -100.0, "> 0"),
    ("Gamma", -30.0, ">= 0"),
    ("L", -0.01, ">= 0"),
    ("nu", -1.0, ">= 0"),
    ("sigma_m", -1.0, ">= 0"),
    ("m_s_nominal", 0.0, "> 0"),
    ("m_s_nominal", -600.0, "> 0"),
    ("tau_nominal", -0.04, ">= 0"),
    ("tau_nominal", math.nan, ">= 0"),
    ("tau_nominal", math.inf, ">= 0"),
    ("fls_width", 0.0, "> 0"),
    ("fls_width", -80.0, "> 0"),
    ("fls_width", math.nan, "> 0"),
    ("K", math.nan, "> 0"),
    ("Gamma", math.inf, ">= 0"),
    ("W_max", 0.0, "> 0"),
    ("W_max", math.nan, "> 0"),
    ("U_max", -1.0, "> 0"),
    ("O_epsilon", 0.0, "> 0"),
    ("pe_check_interval", 0.0, "> 0"),
    ("law", "ftt", "one of 'ft', 'emod', 'sigma', 'gradient', 'frozen'"),
    ("filter_hold", "linear", "one of 'foh', 'zoh'"),
    ("K", "10", "finite number > 0"),
]


@pytest.mark.parametrize("name, value, allowed", BAD_VALUES)
def test_each_bad_scalar_gives_one_message_naming_parameter_value_and_range(name, value,
                                                                            allowed):
    problems = ControllerParameters(**{name: value}).validate()
    assert len(problems) == 1, problems
    message = problems[0]
    assert f"Parameter {name} = {value!r}" in message
    assert allowed in message
    assert message.endswith(".")


@pytest.mark.parametrize("centres, fragment", [
    (((-4, -3, 3, 4),) * 2, "has 2 centre sets: it must have one per FLS input, i.e. 3"),
    (((-4, -3, 3, 4), (), (-4, 4)), "mis-shaped"),
    ((), "mis-shaped"),
    ("abc", "mis-shaped"),
    (((-4, math.nan, 3, 4),) * 3, "non-finite or non-numeric"),
    (((-4, math.inf), (1,), (2,)), "non-finite or non-numeric"),
])
def test_bad_centres(centres, fragment):
    problems = ControllerParameters(fls_centres=centres).validate()
    assert len(problems) == 1, problems
    assert "fls_centres" in problems[0] and fragment in problems[0]


def test_bad_fls_inputs_and_scaling():
    (problem,) = ControllerParameters(fls_inputs=("x1", "x9", "x2dot")).validate()
    assert "fls_inputs" in problem and "'x9'" in problem and "x2dot" in problem
    (problem,) = ControllerParameters(fls_inputs=("x1", "x1", "x2")).validate()
    assert "repeats" in problem
    (problem,) = ControllerParameters(fls_input_scaling=(1.0, 0.0, 1.0)).validate()
    assert "fls_input_scaling" in problem and "> 0" in problem
    (problem,) = ControllerParameters(fls_input_scaling=(1.0, 1.0)).validate()
    assert "one per FLS input, i.e. 3" in problem


def test_bad_initial_weights():
    (problem,) = ControllerParameters(W_hat_initial=(0.0,) * 63).validate()
    assert "W_hat_initial has 63 entries" in problem and "64" in problem
    (problem,) = ControllerParameters(W_hat_initial=math.nan).validate()
    assert "W_hat_initial" in problem and "finite" in problem
    (problem,) = ControllerParameters(W_hat_initial=1000.0).validate()  # norm 8000 > 2000
    assert "norm 8000" in problem and "W_max = 2000.0" in problem


def test_lists_are_accepted_and_coerced_to_tuples():
    p = ControllerParameters(fls_centres=[[-1, 1], [-1, 1], [-1, 1]], fls_inputs=["x1", "x2",
                                                                                 "S"])
    assert p.validate() == []
    assert p.fls_centres == ((-1, 1),) * 3 and p.n_rules == 8
    hash(p)


def test_all_problems_are_collected_and_raised_together():
    p = ControllerParameters(kappa=-1.0, ell=0.0, law="nope", tau_nominal=-0.1)
    problems = p.validate()
    assert len(problems) == 4
    with pytest.raises(ControllerConfigurationError) as info:
        p.check()
    assert isinstance(info.value, ValueError)
    assert info.value.problems == problems
    text = str(info.value)
    assert text.startswith("The controller configuration has 4 problems:")
    for name in ("kappa", "ell", "law", "tau_nominal"):
        assert f"Parameter {name} =" in text


def test_controller_refuses_bad_parameters_and_step_size():
    with pytest.raises(ControllerConfigurationError, match="kappa"):
        AdaptiveSuspensionController(ControllerParameters(kappa=0.0), 1e-3)
    with pytest.raises(ControllerConfigurationError, match="step_size = 0.0"):
        AdaptiveSuspensionController(ControllerParameters(), 0.0)
    with pytest.raises(ControllerConfigurationError, match="step_size = nan"):
        AdaptiveSuspensionController(ControllerParameters(), math.nan)
