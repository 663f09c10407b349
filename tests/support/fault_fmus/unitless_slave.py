"""Test-only FMU whose variables have no units: its model description must still validate."""

from __future__ import annotations

from fmu_common.slave import TableSlave, Variable


class UnitlessSlave(TableSlave):
    description = "Test FMU without units"
    VARIABLES = (Variable("u", "Real", "input", 0.0, "An input"),
                 Variable("y", "Real", "output", 0.0, "Twice the input"))

    def initialize(self) -> None:
        self.y = 2.0 * self.u

    def step(self, current_time: float, step_size: float) -> bool:
        self.y = 2.0 * self.u
        return True

    def snapshot_core(self) -> dict:
        return {}

    def restore_core(self, state: dict) -> None:
        pass
