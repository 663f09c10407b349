"""The names the quarter car's master connects, and the check of a controller's force
output: the quarter car's side of the wiring table (:func:`cosim.engine.wiring.
quarter_car_table`) and of the master's own columns (:mod:`cosim.engine.wired_master`).
:mod:`cosim.engine.master` re-exports them.
"""

from __future__ import annotations

from cosim.engine.fmu_instance import FMUInstance
from cosim.errors import ConfigurationError

__all__ = ["COUPLING_PARAMETER", "DELAYED_CONNECTION", "DELAYED_RATE_INPUT",
           "MASTER_DESCRIPTIONS", "MASTER_UNITS", "RAMPS_PARAMETER", "ROAD_INPUTS",
           "SENSOR_CONNECTIONS", "check_no_feedthrough"]

#: Plant outputs the paper's controller senses (Remark 2 of the paper: x1, x2 and dx2/dt).
#: Any controller FMU is wired the same way, by name: each of its inputs receives the plant
#: output of the same name (the BaselineController's x1, x2, x3, x4), see
#: :func:`cosim.engine.wiring.quarter_car_table`.
SENSOR_CONNECTIONS = (
    ("plant.body_displacement", "controller.body_displacement"),
    ("plant.body_velocity", "controller.body_velocity"),
    ("plant.body_acceleration", "controller.body_acceleration"),
)
#: The delayed connection: controller command -> delay buffer -> plant.
DELAYED_CONNECTION = ("controller.actuator_force", "plant.actuator_force")
#: The plant input of the delayed force's rate over a step (from the delay buffer).
DELAYED_RATE_INPUT = "plant.actuator_force_rate"
#: The controller parameter the master sets to what the plant's acceleration contains.
COUPLING_PARAMETER = "coupling_delay_steps"
#: The baseline controller's parameter that says the delayed force is a line over each step.
RAMPS_PARAMETER = "force_ramps"
#: Plant inputs written from the road.
ROAD_INPUTS = ("plant.road_height", "plant.road_velocity")

#: Units of the master's own columns.
MASTER_UNITS = {"road_height": "m", "road_velocity": "m/s", "actuator_force_delayed": "N",
                "actuator_force_delayed_rate": "N/s", "actuator_force": "N"}
#: Descriptions of the master's own columns.
MASTER_DESCRIPTIONS = {
    "road_height": "road height z_r(t_k) applied over the step",
    "road_velocity": "road slope over the step, (z_r(t_k+1) - z_r(t_k))/h",
    "actuator_force_delayed": "force the plant received at t_k: U(t_k - tau)",
    "actuator_force_delayed_rate": "slope of the delayed force over the step, "
                                   "(U(t_k+1 - tau) - U(t_k - tau))/h (0 when held)",
    "actuator_force": "the controller's force command U(t_k)",
}


def check_no_feedthrough(instance: FMUInstance, output: str) -> None:
    """Refuse a controller whose force output depends on its inputs within a step."""
    md = instance.model_description
    for unknown in md.outputs:
        if unknown.variable.name == output:
            deps = unknown.dependencies
            if deps is None or any(d.causality == "input" for d in deps):
                raise ConfigurationError(
                    f"The controller output {output!r} of {instance.path.name} declares a direct "
                    f"dependency on its inputs (or no dependency list); the master requires a "
                    f"force command without direct feedthrough so that the loop delay is exactly "
                    f"the configured one.")
            return
    raise ConfigurationError(f"{instance.path.name} has no output {output!r}.")
