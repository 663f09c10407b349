"""The shared step outline (fmu_common.core_slave.CoreSlave) on a tiny core, the slave
instantiated directly (no FMI): each outcome of a step and the FMI status it maps onto."""

from __future__ import annotations

import math

import pytest
from pythonfmu.enums import Fmi2Status

from fmu_common.core_slave import CoreSlave, force_limit
from fmu_common.errors import DivergenceError, ParameterError, StepError
from fmu_common.slave import FmiRefusal, Variable

H = 0.1
#: The sum at which the tiny core "diverges".
LIMIT = 1000.0


class _SumCore:
    """Adds its input to a running sum; a fixed step; |sum| > LIMIT diverges."""

    def __init__(self, h: float):
        self.h, self.total, self.steps = h, 0.0, 0

    def step(self, u: float, h: float) -> None:
        if h != self.h:
            raise StepError(f"The step size {h!r} s differs from the fixed step {self.h!r} s.")
        total = self.total + u
        if abs(total) > LIMIT:
            raise DivergenceError(f"The sum {total!r} exceeds {LIMIT!r}.")
        self.total, self.steps = total, self.steps + 1


class TinySlave(CoreSlave):
    VARIABLES = (
        Variable("max_step", "Real", "parameter", 0.5, "Longest first step", "s"),
        Variable("u", "Real", "input", 0.0, "Added every step"),
        Variable("w", "Real", "input", 0.0, "Only checked to be finite"),
        Variable("total", "Real", "output", None, "The running sum"),
    )
    STEP_INPUTS = ("u", "w")
    HELD = "the sum is held"
    FIXED_STEP = "The tiny core needs a fixed step."

    def initialize(self) -> None:
        self.core = None
        self.total = 0.0

    def build_core(self, step_size: float) -> None:
        if step_size > self.max_step:
            raise ParameterError(f"The first step {step_size!r} s is longer than max_step = "
                                 f"{self.max_step!r} s.")
        self.core = _SumCore(step_size)

    def advance_core(self, inputs: tuple, step_size: float) -> None:
        self.core.step(inputs[0], step_size)

    def copy_outputs(self) -> None:
        self.total = self.core.total


def _started(**parameters) -> TinySlave:
    slave = TinySlave(instance_name="tiny", resources=None)
    for name, value in parameters.items():
        setattr(slave, name, value)
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def _errors(slave: TinySlave) -> list[str]:
    return [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]


def test_a_step_advances_the_core_and_copies_the_outputs():
    slave = _started()
    slave.u = 2.5
    assert slave.do_step(0.0, H) is True
    assert slave.do_step(H, H) is True
    assert slave.total == 5.0
    assert slave.core.steps == 2
    assert _errors(slave) == []


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_input_is_discarded_with_the_outputs_held(bad):
    slave = _started()
    slave.u = 1.0
    assert slave.do_step(0.0, H) is True
    slave.w = bad
    assert slave.do_step(H, H) is False  # fmi2Discard
    assert slave.total == 1.0 and slave.core.steps == 1
    (message,) = _errors(slave)
    assert f"(u, w) = (1.0, {bad!r})" in message
    assert "the step is discarded and the sum is held" in message


class _LargeInputs(TinySlave):
    STEP_INPUTS = ("w", "w")  # two large finite values whose sum overflows

    def advance_core(self, inputs: tuple, step_size: float) -> None:
        self.core.step(0.0, step_size)


def test_finite_inputs_whose_sum_overflows_are_not_taken_for_non_finite():
    slave = _LargeInputs(instance_name="large", resources=None)
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    slave.w = 1.7e308
    assert slave.do_step(0.0, H) is True
    assert _errors(slave) == []


def test_a_step_error_is_a_refusal_naming_why():
    slave = _started()
    assert slave.do_step(0.0, H) is True
    with pytest.raises(FmiRefusal, match="differs from the fixed step 0.1 s. The tiny core "
                                         "needs a fixed step."):
        slave.do_step(H, 2 * H)  # fmi2Fatal
    assert "needs a fixed step" in _errors(slave)[-1]


def test_a_divergence_is_discarded_with_the_outputs_held():
    slave = _started()
    slave.u = 600.0
    assert slave.do_step(0.0, H) is True
    assert slave.do_step(H, H) is False  # 1200 > LIMIT: fmi2Discard
    assert slave.total == 600.0
    (message,) = _errors(slave)
    assert "exceeds 1000.0" in message and "the sum is held" in message


def test_a_core_that_cannot_be_built_for_the_first_step_is_a_refusal():
    slave = _started(max_step=0.05)
    with pytest.raises(FmiRefusal, match="longer than max_step = 0.05 s"):
        slave.do_step(0.0, H)


def test_force_limit_reads_zero_as_off_and_refuses_negatives_and_nan():
    assert force_limit(0.0) == (math.inf, [])
    assert force_limit(250) == (250.0, [])
    for bad in (-1.0, math.nan, True, "100"):
        limit, problems = force_limit(bad)
        assert limit == math.inf
        expected = (f"Parameter U_max = {bad!r} is out of range: the force limit must be >= 0 N "
                    f"(0 switches it off).")
        assert problems == [expected]
