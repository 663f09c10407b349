"""Test-only FMU: the quarter-car plant with a fault injected at a chosen time.

``fault_mode``: 0 none; 1 the step returns False (fmi2Discard) with an Error log;
2 the step raises inside the guarded step (the base class turns it into Discard);
3 the outputs become NaN; 4 ``do_step`` raises past the guard (pythonfmu: fmi2Fatal).
"""

from __future__ import annotations

from fmu_common.slave import Variable
from fmu_plant.quarter_car_plant_slave import QuarterCarPlant


class FaultyQuarterCarPlant(QuarterCarPlant):
    VARIABLES = QuarterCarPlant.VARIABLES + (
        Variable("fault_time", "Real", "parameter", 1e9, "Time of the injected fault", "s"),
        Variable("fault_mode", "Integer", "parameter", 0, "Kind of fault (see the module)"),
    )

    def _faulty(self, current_time):
        return self.fault_mode and current_time >= self.fault_time - 1e-12

    def step(self, current_time, step_size):
        if self._faulty(current_time):
            if self.fault_mode == 1:
                self.log_error(f"{self.instance_name}: injected Discard at t = {current_time} s.")
                return False
            if self.fault_mode == 2:
                raise RuntimeError("injected exception")
        ok = super().step(current_time, step_size)
        if self._faulty(current_time) and self.fault_mode == 3:
            self.body_displacement = float("nan")
        return ok

    def do_step(self, current_time, step_size):
        if self._faulty(current_time) and self.fault_mode == 4:
            raise RuntimeError("injected unguarded exception")
        return super().do_step(current_time, step_size)
