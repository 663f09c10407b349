"""A do-nothing FMU with the controller's interface (3 inputs, 9 outputs), for the
benchmark of the FMI call floor: what a setReal, getReal and doStep through pythonfmu cost
when the slave does no work (``benchmarks/cosim_speed.py``)."""

from __future__ import annotations

from fmu_common.slave import TableSlave, Variable

_INPUTS = tuple(Variable(f"u{i}", "Real", "input", 0.0, f"Input {i}") for i in range(3))
_OUTPUTS = tuple(Variable(f"y{i}", "Real", "output", 0.0, f"Output {i}") for i in range(9))


class NullSlave(TableSlave):
    """Steps without computing anything."""

    description = "Benchmark FMU that does nothing"
    VARIABLES = _INPUTS + _OUTPUTS

    def initialize(self) -> None:
        pass

    def step(self, current_time: float, step_size: float) -> bool:
        return True

    def snapshot_core(self) -> dict:
        return {}

    def restore_core(self, state: dict) -> None:
        pass
