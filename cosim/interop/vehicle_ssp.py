r"""The full vehicle's closed loop as an SSP 1.0 system: ``cosim export-ssp --vehicle full``.

The quarter car's SSP (:mod:`cosim.interop.ssp`) four times over one plant. The archive
holds thirteen components, every one with its own FMU file under ``resources/`` (so that
no importer has to tell instances of one file apart):

==========================  ==========================  ======================================
component                   FMU                         role
==========================  ==========================  ======================================
``road_fl`` ... ``road_rr``  ``RoadPlayer_<c>.fmu``      the corner's road, a table of its own
``controller_<c>``          ``SuspensionController_<c>`` (or ``BaselineController_<c>``)
``delay_<c>``               ``InputDelay_<c>.fmu``      the corner's delay, tau - h (as there)
``plant``                   ``VehicleRidePlant.fmu``    the full vehicle
==========================  ==========================  ======================================

with ``c`` in ``fl, fr, rl, rr`` and the connections of the project's master for the
vehicle (:func:`cosim.engine.wiring.vehicle_table`), by the plant's per-corner names: road
``c`` into ``road_height_<c>`` and ``road_velocity_<c>``, each controller input ``n`` from
the plant output ``n_<c>``, the controller's force through delay ``c`` into
``actuator_force_<c>`` and ``actuator_force_rate_<c>``.

The roads. Each RoadPlayer plays a table of its corner's road
(:func:`cosim.roads.vehicle.make_vehicle_road`) sampled at the communication points
:math:`t_0 + k h`, :math:`k = 0 \dots n + 1`: the very samples the master reads. Every
RoadPlayer copy holds the four tables, ``resources/road_table_<c>.csv``, and the SSD sets
each player's String parameter ``table`` to its own: the four copies have one GUID, and
libcosim unpacks an FMU once per GUID (its cache), so the four players read one folder.
Each copy also holds its own corner's table under the default name ``road_table.csv``, for
the hosts that set no String parameter (fmpy.ssp: :data:`DEFAULT_STRINGS`).

A rear wheel's road is its front wheel's delayed by wheelbase / speed; when that is a
whole number of steps the rear table is the front table shifted by that number of rows,
bit for bit (before the front wheel's start, the road's first height held).

Everything the quarter car's module says of a Jacobi master holds corner by corner: each
controller's ``coupling_delay_steps`` (``force_ramps`` of a baseline) is set as there for
its own delay, so a Jacobi host that reads the initial outputs computes the master's loop.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.engine.experiment import Experiment
from cosim.errors import ConfigurationError
from cosim.interop.ssp import (
    COMPONENTS,
    DELAY_COUPLING_STEPS,
    ROAD_TABLE,
    SSDComponent,
    loop_spec,
    road_table_csv,
    system_ssd,
)
from cosim.interop.ssp_archive import pack_ssp, ssp_path
from cosim.roads.vehicle import CORNERS
from fmu_road.road_profile import ROADS

__all__ = ["DEFAULT_STRINGS", "PLANT_MODEL", "VEHICLE_SYSTEM", "VehicleLoopSpec",
           "export_vehicle_ssp", "table_name", "vehicle_components", "vehicle_connections",
           "vehicle_loop_spec"]

#: The SSD's system name.
VEHICLE_SYSTEM = "ActiveSuspensionVehicle"
#: The plant's model identifier.
PLANT_MODEL = "VehicleRidePlant"
#: The String parameters whose default gives what the SSD sets (each RoadPlayer copy's
#: default table is its own corner's): what a host that sets no String may leave.
DEFAULT_STRINGS = tuple(f"road_{c}.table" for c in CORNERS)


def table_name(corner: str) -> str:
    """The file name of corner ``corner``'s road table in each RoadPlayer's resources."""
    return f"road_table_{corner}.csv"


@dataclass
class VehicleLoopSpec:
    """What the vehicle's SSP describes: the time grid, each corner's road table
    ``(times, heights)``, delay and controller parameters, and the plant's parameters."""

    start_time: float
    stop_time: float
    step: float
    road_tables: dict[str, tuple]
    delays: dict[str, float]
    controller_parameters: dict[str, dict]
    plant_parameters: dict = field(default_factory=dict)
    controller_model: str = COMPONENTS["controller"]
    name: str = VEHICLE_SYSTEM


def vehicle_loop_spec(experiment: Experiment, delays: dict[str, float],
                      controller_parameters: dict[str, dict] | None = None,
                      plant_parameters: dict | None = None,
                      controller_model: str = COMPONENTS["controller"]) -> VehicleLoopSpec:
    """The :class:`VehicleLoopSpec` of a vehicle experiment
    (:func:`cosim.engine.vehicle_run.vehicle_experiment`, its road a
    :class:`~cosim.roads.vehicle.VehicleRoad`), with each corner's delay and controller
    parameters (``{corner: ...}``); each corner's controller parameters are completed as
    :func:`cosim.interop.ssp.loop_spec` completes the quarter car's."""
    n = experiment.check()
    corners = experiment.road.corners
    if set(delays) != set(CORNERS):
        raise ConfigurationError(f"The vehicle's SSP needs a delay for each corner "
                                 f"{', '.join(CORNERS)}; got {', '.join(map(str, delays))}.")
    given = controller_parameters or {}
    times = experiment.start_time + np.arange(n + 2) * experiment.step
    tables, parameters = {}, {}
    for c in CORNERS:
        tables[c] = (times, np.asarray(corners[c].height(times), float))
        corner = Experiment(road=corners[c], stop_time=experiment.stop_time,
                            step=experiment.step, delay=delays[c],
                            start_time=experiment.start_time, past_end=experiment.past_end)
        parameters[c] = loop_spec(corner, dict(given.get(c, {})),
                                  controller_model=controller_model).controller_parameters
    return VehicleLoopSpec(start_time=experiment.start_time, stop_time=experiment.stop_time,
                           step=experiment.step, road_tables=tables, delays=dict(delays),
                           controller_parameters=parameters,
                           plant_parameters=dict(plant_parameters or {}),
                           controller_model=controller_model)


def vehicle_components(spec: VehicleLoopSpec) -> dict[str, str]:
    """Component name -> model identifier, in the SSD's order (roads, controllers, delays,
    the plant: the quarter car's order, corner by corner)."""
    out = {f"road_{c}": "RoadPlayer" for c in CORNERS}
    out.update({f"controller_{c}": spec.controller_model for c in CORNERS})
    out.update({f"delay_{c}": "InputDelay" for c in CORNERS})
    out["plant"] = PLANT_MODEL
    return out


def vehicle_connections(controller_inputs: list[str]) -> tuple[tuple[str, str, str, str], ...]:
    """The connections ``(start, connector, end, connector)`` of the vehicle's loop for a
    controller with the inputs ``controller_inputs``."""
    out = []
    for c in CORNERS:
        out += [(f"road_{c}", "road_height", "plant", f"road_height_{c}"),
                (f"road_{c}", "road_velocity", "plant", f"road_velocity_{c}"),
                (f"controller_{c}", "actuator_force", f"delay_{c}", "u"),
                (f"delay_{c}", "u_delayed", "plant", f"actuator_force_{c}"),
                (f"delay_{c}", "u_delayed_rate", "plant", f"actuator_force_rate_{c}")]
        out += [("plant", f"{name}_{c}", f"controller_{c}", name) for name in controller_inputs]
    return tuple(out)


def _parameters(spec: VehicleLoopSpec, component: str) -> dict:
    kind, _, corner = component.partition("_")
    if kind == "road":
        return {"road": ROADS.index("table"), "step_size": float(spec.step),
                "table": table_name(corner)}
    if kind == "controller":
        return spec.controller_parameters[corner]
    if kind == "delay":
        return {"delay": float(spec.delays[corner]), "coupling_steps": DELAY_COUPLING_STEPS}
    return spec.plant_parameters


def write_vehicle_ssd(spec: VehicleLoopSpec, model_descriptions: dict,
                      sources: dict[str, str]) -> bytes:
    """The ``SystemStructure.ssd`` of the vehicle's loop (``model_descriptions`` and
    ``sources`` by component); every plant output is a connector."""
    names = vehicle_components(spec)
    inputs = [v.name for v in model_descriptions["controller_fl"].modelVariables
              if v.causality == "input"]
    connections = vehicle_connections(inputs)
    used = {comp: {"input": [], "output": []} for comp in names}
    for a, ca, b, cb in connections:
        used[a]["output"].append(ca)
        used[b]["input"].append(cb)
    used["plant"]["output"] = [v.name for v in model_descriptions["plant"].modelVariables
                               if v.causality == "output"]
    elements = [SSDComponent(comp, model_descriptions[comp], sources[comp], used[comp],
                             _parameters(spec, comp)) for comp in names]
    return system_ssd(spec.name, "Adaptive active suspension of the full vehicle: four "
                      "corners of road -> plant, plant sensors -> controller, controller -> "
                      "input delay -> plant", elements, connections, spec.start_time,
                      spec.stop_time, spec.step)


def export_vehicle_ssp(path: str | Path, spec: VehicleLoopSpec,
                       fmus: dict[str, str | Path]) -> Path:
    """Write the vehicle's SSP archive of ``spec`` to ``path`` and return it; ``fmus`` maps
    the model identifiers (``RoadPlayer``, the controller's, ``InputDelay``,
    ``VehicleRidePlant``) to built FMUs, each copied once per component."""
    path = ssp_path(path)
    names = vehicle_components(spec)
    missing = sorted(set(names.values()) - set(fmus))
    if missing:
        raise ConfigurationError(f"The vehicle's SSP needs the FMU(s) {', '.join(missing)}.")
    tables = {c: road_table_csv(*spec.road_tables[c]) for c in CORNERS}
    with tempfile.TemporaryDirectory(prefix="cosim_vehicle_ssp_") as tmp:
        staged: dict[str, Path] = {}
        for comp, model in names.items():
            corner = comp.rpartition("_")[2]
            dst = Path(tmp) / (f"{model}.fmu" if comp == "plant" else f"{model}_{corner}.fmu")
            shutil.copyfile(fmus[model], dst)
            staged[comp] = dst
            if model == "RoadPlayer":
                with zipfile.ZipFile(dst, "a", zipfile.ZIP_DEFLATED) as zf:
                    zf.writestr(f"resources/{ROAD_TABLE}", tables[corner])
                    for c, table in tables.items():
                        zf.writestr(f"resources/{table_name(c)}", table)
        return pack_ssp(path, staged,
                        lambda mds, sources: write_vehicle_ssd(spec, mds, sources))
