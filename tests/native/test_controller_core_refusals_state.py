"""The C controller core's refusals of parameters and its state buffer.

Refusals: every out-of-range parameter is refused by ctl_params_check and ctl_create with
one sentence naming the parameter, its value and its range, as the Python slave refuses
it. For numbers and choices the sentence is the Python one word for word; for the list
parameters the C quotes the text it was given where the Python shows the parsed tuple.

State: a state saved mid-run and loaded back continues bitwise like the run it was taken
from; a buffer that does not fit (truncated, corrupted, another version, magic or rule
count) is refused and leaves the instance as it was.
"""

from __future__ import annotations

import ctypes
import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import ctl_core

from fmu_controller.errors import ControllerConfigurationError

H = 1e-3

#: (parameter values, parameter the message must name); the Python wording is the C one
#: for every case before the first list parameter.
REFUSED = (
    ({"K": 0.0}, "K"), ({"Lambda": -1.0}, "Lambda"), ({"k_s": math.nan}, "k_s"),
    ({"kappa": math.inf}, "kappa"), ({"ell": 0.0}, "ell"),
    ({"m_s_nominal": -600.0}, "m_s_nominal"), ({"fls_width": 0.0}, "fls_width"),
    ({"O_epsilon": -1e-6}, "O_epsilon"), ({"pe_check_interval": 0.0}, "pe_check_interval"),
    ({"Gamma": -1.0}, "Gamma"), ({"L": -0.01}, "L"), ({"nu": math.nan}, "nu"),
    ({"sigma_m": -1e-20}, "sigma_m"), ({"tau_nominal": math.inf}, "tau_nominal"),
    ({"W_max": 0.0}, "W_max"), ({"W_max": math.nan}, "W_max"), ({"U_max": -1.0}, "U_max"),
    ({"U_max": math.nan}, "U_max"), ({"coupling_delay_steps": -1}, "coupling_delay_steps"),
    ({"law": "fast"}, "law"), ({"filter_hold": "cubic"}, "filter_hold"),
    ({"integrator": "rk4"}, "integrator"), ({"W_hat_initial": math.nan}, "W_hat_initial"),
    ({"W_hat_initial": 300.0}, "W_hat_initial"),
    ({"fls_centres": "a,b"}, "fls_centres"), ({"fls_input_scaling": "x"}, "fls_input_scaling"),
    # the list parameters: the same rule, the text quoted as given
    ({"fls_inputs": "x1,q,x2"}, "fls_inputs"), ({"fls_inputs": "x1,x1,x2"}, "fls_inputs"),
    ({"fls_centres": "1,nan"}, "fls_centres"), ({"fls_centres": "1,2;3"}, "fls_centres"),
    ({"fls_input_scaling": "0"}, "fls_input_scaling"),
    ({"fls_input_scaling": "1,2"}, "fls_input_scaling"),
)
WORD_FOR_WORD = 26


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return ctl_core.library(tmp_path_factory)


def python_problems(values: dict) -> list[str]:
    with pytest.raises(ControllerConfigurationError) as refused:
        ctl_core.PyCore(values)
    return refused.value.problems


@pytest.mark.parametrize(("index", "case"), list(enumerate(REFUSED)), ids=lambda c: str(c))
def test_each_out_of_range_parameter_is_refused_naming_it(lib, index, case):
    values, name = case
    problems = ctl_core.c_problems(lib, values)
    assert len(problems) == 1, problems
    assert problems[0].startswith(f"Parameter {name} ")
    if isinstance(values[name], str):
        assert f"'{values[name]}'" in problems[0]  # the value as given
    py = python_problems(values)
    if index < WORD_FOR_WORD:
        assert problems == py
    else:
        assert len(py) == 1 and py[0].startswith(f"Parameter {name} ")
    with pytest.raises(ValueError, match=f"Parameter {name} "):
        ctl_core.CCore(lib, values)  # ctl_create returns NULL after reporting the same


def test_every_problem_is_reported_at_once(lib):
    values = {"K": 0.0, "law": "fast", "U_max": -5.0, "fls_inputs": "x1,zz"}
    problems = ctl_core.c_problems(lib, values)
    names = [p.split()[1] for p in problems]
    assert names == ["U_max", "K", "law", "fls_inputs", "fls_input_scaling"]
    assert names == [p.split()[1] for p in python_problems(values)]  # the same order


def test_an_overlong_text_is_refused_naming_it(lib):
    size = ctl_core.header_constant("CTL_TEXT_SIZE")
    p = ctl_core.c_params(lib, {})
    assert lib.ctl_params_set_text(ctypes.byref(p), b"fls_centres", b"1," * size) == 1
    messages = []
    report = ctl_core.REPORT(lambda ctx, m: messages.append(m.decode()))
    assert lib.ctl_params_check(ctypes.byref(p), report, None) == 1
    assert messages[0].startswith("Parameter fls_centres is longer than")
    assert lib.ctl_params_set_text(ctypes.byref(p), b"no_such", b"x") == -1


def test_defaults_and_lists_give_the_rule_counts(lib):
    def rules(values):
        return lib.ctl_params_n_rules(ctypes.byref(ctl_core.c_params(lib, values)))

    assert rules({}) == 64
    assert rules({"fls_inputs": "S,Sdot", "fls_centres": "-1,0,1;-2,2",
                  "fls_input_scaling": "1"}) == 6
    assert rules({"K": -1.0}) == 0


NUMBERS = st.sampled_from(("1", "-2.5", " 3e-1", "4 ", "+7", ".5", "-0", "2E1"))
FAULTS = st.sampled_from(("", " ", "inf", "nan", "x", "1e", "0", "-1"))
SIGNALS = ("x1", "x2", "x2dot", "S", "Sdot")


@st.composite
def list_texts(draw):
    """fls_inputs, fls_centres and fls_input_scaling texts: mostly usable (spaces, one list
    for all inputs or one per input, one scale for all), sometimes with one fault."""
    def items(count, fault):
        values = [draw(NUMBERS) for _ in range(count)]
        if fault:
            values.insert(draw(st.integers(0, count)), draw(FAULTS))
        return ",".join(values)

    names = list(draw(st.permutations(SIGNALS)))[:draw(st.integers(1, 3))]
    fault = draw(st.integers(0, 9))  # 1-3: a fault in one of the three texts
    if fault == 1:
        names.append(draw(st.sampled_from(("q", "", names[0]))))
    n = len(names)
    inputs = ",".join(draw(st.sampled_from(("", " "))) + name for name in names)
    sets = 1 if draw(st.booleans()) else draw(st.sampled_from((n, n, n + 1)))
    centres = ";".join(items(draw(st.integers(1, 3)), fault == 2 and i == 0)
                       for i in range(sets))
    scaling = items(1 if draw(st.booleans()) else n, fault == 3)
    return {"fls_inputs": inputs, "fls_centres": centres, "fls_input_scaling": scaling}


@settings(max_examples=300, deadline=None)
@given(values=list_texts())
def test_the_list_parameters_are_read_as_the_slave_reads_them(lib, values):
    """Random texts of the three list parameters: the C accepts exactly what the slave
    accepts, and then finds the same number of rules."""
    problems = ctl_core.c_problems(lib, values)
    try:
        py = ctl_core.PyCore(values)
    except ControllerConfigurationError as refused:
        assert problems, refused.problems
        return
    assert not problems
    assert lib.ctl_params_n_rules(ctypes.byref(ctl_core.c_params(lib, values))) == (
        py.slave.params.n_rules)


# --- state ------------------------------------------------------------------------------
def drive(core, first: int, count: int) -> np.ndarray:
    rows = []
    for k in range(first, first + count):
        t = k * H
        status = core.step(0.04 * math.sin(9 * t), 0.36 * math.cos(9 * t),
                           -3.2 * math.sin(9 * t) + 0.3 * math.sin(150 * t), H)
        assert status == ctl_core.OK, core.message()
        rows.append(core.outputs())
    return np.array(rows)


@pytest.mark.parametrize("values", [{}, {"law": "emod", "integrator": "euler",
                                         "tau_nominal": 0.0123, "U_max": 300.0}])
def test_save_step_load_step_is_bitwise_equal(lib, values):
    core = ctl_core.CCore(lib, values)
    drive(core, 0, 150)
    state = core.save()
    first = drive(core, 150, 120)
    end = core.save()
    assert core.load(state) == ctl_core.OK, core.message()
    again = drive(core, 150, 120)
    np.testing.assert_array_equal(first, again)
    assert core.save() == end
    fresh = ctl_core.CCore(lib, values)  # another instance, never stepped
    assert fresh.load(state) == ctl_core.OK
    np.testing.assert_array_equal(drive(fresh, 150, 120), first)


def test_a_state_of_another_history_length_is_loaded(lib):
    """Same rules, another delay: the history is reallocated and the run continues as the
    saved one does."""
    source, target = ctl_core.CCore(lib, {"tau_nominal": 0.08}), ctl_core.CCore(lib, {})
    drive(source, 0, 100)
    drive(target, 0, 10)
    state = source.save()
    expected = drive(source, 100, 50)
    assert target.load(state) == ctl_core.OK
    np.testing.assert_array_equal(drive(target, 100, 50), expected)


def test_a_state_from_before_the_first_step_restarts_the_run(lib):
    core = ctl_core.CCore(lib, {})
    initial = core.save()
    expected = drive(core, 0, 30)
    assert core.load(initial) == ctl_core.OK
    assert lib.ctl_step_size(core.handle) == 0.0
    np.testing.assert_array_equal(drive(core, 0, 30), expected)


def refit_checksum(state: bytes) -> bytes:
    body = state[:-8]
    h = 14695981039346656037
    for byte in body:
        h = ((h ^ byte) * 1099511628211) % 2**64
    return body + struct.pack("=Q", h)


def bad_states(state: bytes, other_rules: bytes) -> dict[str, bytes]:
    middle = len(state) // 2
    return {
        "empty": b"",
        "header only": state[:32],
        "truncated": state[:-1],
        "one byte more": state + b"\0",
        "corrupted": state[:middle] + bytes([state[middle] ^ 0x10]) + state[middle + 1:],
        "magic": b"XTSC" + state[4:],
        "version": refit_checksum(state[:4] + struct.pack("=I", 99) + state[8:]),
        "size field": refit_checksum(state[:8] + struct.pack("=Q", 12) + state[16:]),
        "another rule count": other_rules,
    }


@pytest.mark.parametrize("kind", ["empty", "header only", "truncated", "one byte more",
                                  "corrupted", "magic", "version", "size field",
                                  "another rule count"])
def test_a_state_that_does_not_fit_is_refused_and_changes_nothing(lib, kind):
    core = ctl_core.CCore(lib, {})
    other = ctl_core.CCore(lib, {"fls_inputs": "x2dot", "fls_input_scaling": "1"})
    drive(other, 0, 5)
    drive(core, 0, 80)
    state = core.save()
    drive(core, 80, 20)
    before = core.save()
    buffer = bad_states(state, other.save())[kind]
    assert core.load(buffer) == ctl_core.ERROR
    assert core.message().startswith("The controller state was refused: ")
    assert core.message().endswith("the instance is unchanged.")
    assert core.save() == before
    reference = ctl_core.CCore(lib, {})
    reference.load(before)
    np.testing.assert_array_equal(drive(core, 100, 20), drive(reference, 100, 20))


def test_reset_returns_to_the_start(lib):
    core = ctl_core.CCore(lib, {"W_hat_initial": 2.0})
    initial_outputs, initial = core.outputs(), core.save()
    assert initial_outputs[6] == pytest.approx(16.0)  # W_norm = sqrt(64) * 2
    np.testing.assert_array_equal(initial_outputs[9:], 2.0)
    drive(core, 0, 41)  # odd: the Phi rows are in their other turn
    lib.ctl_reset(core.handle)
    assert core.save() == initial
    fresh = ctl_core.CCore(lib, {"W_hat_initial": 2.0})
    np.testing.assert_array_equal(drive(core, 0, 30), drive(fresh, 0, 30))
