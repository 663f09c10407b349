r"""The closed loop as an SSP 1.0 system: ``cosim export-ssp``.

The archive (``.ssp``, a zip) holds ``SystemStructure.ssd`` and, under
``resources/``, four FMUs built from source:

=============  ======================  ============================================
component      FMU                     role
=============  ======================  ============================================
``road``       ``RoadPlayer.fmu``      z_r(t_k) and the slope over the coming step
``controller`` ``SuspensionController`` the adaptive controller, U(t_k)
``delay``      ``InputDelay.fmu``      the actuator delay tau, compensated for the
                                       step its own boundary costs (delay tau - h)
``plant``      ``QuarterCarPlant.fmu`` the quarter car
=============  ======================  ============================================

and the connections of the project's master (:mod:`cosim.engine.master`): the road
into the plant, the sensors x1, x2, dx2/dt into the controller, and the force
command through the delay into the plant, with the slope of the delayed force over
the coming step into the plant's ``actuator_force_rate``. A baseline controller
(``BaselineController.fmu``, :mod:`fmu_baseline`) takes the controller's place; each of
its inputs is connected, as in the master, to the plant output of the same name. Every
parameter of every FMU is written into one inline parameter set per component, named
:data:`PARAMETER_SET`; the ``DefaultExperiment`` carries start and stop time and
an Open Simulation Platform annotation with the fixed step.

Why a Jacobi SSP master reproduces the project's master
--------------------------------------------------------
At every communication point a Jacobi master hands each FMU the outputs the
others produced at the same point, then steps them all. The controller's
U(t_k) and the plant's y(t_k) are states (no direct feedthrough), the road
player outputs z_r(t_k) and the slope over [t_k, t_k+1] at t_k, and the delay
FMU outputs U(t_k - tau) at t_k because it delays its samples by tau - h (its
output at t_k can only use inputs up to t_k-1). Every input is therefore the
value the project's master sets, and the loop delay is still tau. The delay FMU's
``u_delayed_rate`` at t_k is the slope over [t_k, t_k+1] whenever its own line
(tau - h) is at least a step (tau >= 2h), so the plant receives the force as the
master gives it, a straight line over every step, and the controller's
``coupling_delay_steps`` is set to 0 to match (1 for tau < 2h, where the force is
held).

The prefixes ``ssd:``, ``ssc:``, ``ssv:`` are the ones Ecos and libcosim
expect literally (they do not resolve XML namespaces).
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from cosim.build.fmus import build_fmu
from cosim.build.model_description import UNIT_BASE_EXPONENTS, xml_value
from cosim.engine.delay import coupling_steps_for
from cosim.engine.lqr import refuse_weights
from cosim.errors import ConfigurationError
from cosim.interop.ssp_archive import pack_ssp, ssp_path
from cosim.roads import BumpRoad, FlatRoad
from fmu_common.delay_line import DelayConfigurationError, DelayLine
from fmu_delay.compensation import compensated_delay
from fmu_road.road_profile import ROADS

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
#: Name of the parameter set of every component (Ecos applies a set only when named at init).
PARAMETER_SET = "experiment"
#: Name of the SSD's system.
SYSTEM_NAME = "ActiveSuspensionLoop"
#: File name of the road table inside the RoadPlayer FMU's resources (sampled roads).
ROAD_TABLE = "road_table.csv"

#: Component name -> model identifier (with the paper's controller; see :func:`components`).
COMPONENTS = {"road": "RoadPlayer", "controller": "SuspensionController", "delay": "InputDelay",
              "plant": "QuarterCarPlant"}

#: (start component, start connector, end component, end connector), with the paper's
#: controller (see :func:`loop_connections`).
CONNECTIONS = (
    ("road", "road_height", "plant", "road_height"),
    ("road", "road_velocity", "plant", "road_velocity"),
    ("controller", "actuator_force", "delay", "u"),
    ("delay", "u_delayed", "plant", "actuator_force"),
    ("delay", "u_delayed_rate", "plant", "actuator_force_rate"),
    ("plant", "body_displacement", "controller", "body_displacement"),
    ("plant", "body_velocity", "controller", "body_velocity"),
    ("plant", "body_acceleration", "controller", "body_acceleration"),
)
#: The steps the master adds at the delay FMU's boundary (Jacobi: one).
DELAY_COUPLING_STEPS = 1
#: Outputs exposed as connectors besides the connected ones (so importers record them).
EXTRA_OUTPUTS = {"plant": ("body_displacement", "body_velocity", "body_acceleration",
                           "wheel_displacement", "wheel_velocity", "suspension_stroke",
                           "tire_force", "tire_load_ratio")}


def loop_connections(controller_inputs: list[str]) -> tuple[tuple[str, str, str, str], ...]:
    """:data:`CONNECTIONS` for a controller with the inputs ``controller_inputs``: each fed
    by the plant output of the same name, as the project's master wires it."""
    others = [c for c in CONNECTIONS if (c[0], c[2]) != ("plant", "controller")]
    return (*others, *(("plant", name, "controller", name) for name in controller_inputs))


def _register_namespaces() -> None:
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


@dataclass
class LoopSpec:
    """What the SSP describes: the experiment and the parameters of the components.

    ``road_parameters`` are those of the RoadPlayer (``road``, ``amplitude`` ...);
    ``road_table`` is the ``(times, heights)`` of a sampled road, bundled into the
    RoadPlayer FMU when given.
    """

    start_time: float
    stop_time: float
    step: float
    delay: float
    road_parameters: dict
    controller_parameters: dict = field(default_factory=dict)
    plant_parameters: dict = field(default_factory=dict)
    road_table: tuple | None = None
    name: str = SYSTEM_NAME
    controller_model: str = COMPONENTS["controller"]
    """The controller component's FMU: ``SuspensionController`` or ``BaselineController``."""


def components(spec: LoopSpec) -> dict[str, str]:
    """Component name -> model identifier of the loop ``spec`` describes."""
    return {**COMPONENTS, "controller": spec.controller_model}


def loop_spec(experiment, controller_parameters: dict | None = None,
              plant_parameters: dict | None = None,
              controller_model: str = COMPONENTS["controller"]) -> LoopSpec:
    """The :class:`LoopSpec` of a :class:`cosim.engine.experiment.Experiment`.

    The bump and the flat road become RoadPlayer parameters; any other road is
    sampled at the communication points :math:`t_0 + k h`, :math:`k = 0 \\dots n + 1`,
    into a table, so that the player returns exactly the master's samples.
    The controller's ``tau_nominal`` defaults to the experiment's delay, as in
    :func:`cosim.engine.controllers.make_controller`, and the paper's controller's
    ``coupling_delay_steps`` to what the plant's acceleration then contains
    (:func:`delay_ramps`); ``controller_model`` names the controller's FMU.
    """
    n = experiment.check()
    road = experiment.road
    h, t0 = experiment.step, experiment.start_time
    table = None
    if isinstance(road, BumpRoad):
        road_parameters = {"road": ROADS.index("bump"), "amplitude": float(road.amplitude),
                           "length": float(road.length), "speed": float(road.speed)}
    elif isinstance(road, FlatRoad):
        road_parameters = {"road": ROADS.index("flat")}
    else:
        times = t0 + np.arange(n + 2) * h
        table = (times, np.asarray(road.height(times), float))
        road_parameters = {"road": ROADS.index("table")}  # table: the default ROAD_TABLE
    road_parameters["step_size"] = float(h)
    controller = {"tau_nominal": float(experiment.delay)}
    ramps = delay_ramps(experiment.delay, h)
    if controller_model == "SuspensionController":
        controller["coupling_delay_steps"] = coupling_steps_for(ramps)
    else:  # a baseline: its predictor models the force the plant receives
        controller["force_ramps"] = ramps
    controller.update(controller_parameters or {})
    refuse_weights(controller, f"the SSP's {controller_model}")
    return LoopSpec(start_time=t0, stop_time=experiment.stop_time, step=h,
                    delay=experiment.delay, road_parameters=road_parameters,
                    controller_parameters=controller,
                    plant_parameters=dict(plant_parameters or {}), road_table=table,
                    controller_model=controller_model)


def delay_ramps(delay: float, step: float) -> bool:
    """True when the delay FMU's line, tau - h, knows the slope over the coming step
    (tau >= 2h): the plant then receives the force as a line (see the module docstring)."""
    try:
        return DelayLine(compensated_delay(delay, step, DELAY_COUPLING_STEPS), step).ramps
    except DelayConfigurationError:  # tau < h: the delay FMU refuses it at its first step
        return False


def _component_parameters(spec: LoopSpec) -> dict[str, dict]:
    return {"road": spec.road_parameters, "controller": spec.controller_parameters,
            "delay": {"delay": float(spec.delay), "coupling_steps": DELAY_COUPLING_STEPS},
            "plant": spec.plant_parameters}


def _parameter_values(md, overrides: dict) -> list[tuple[str, str, object, str | None]]:
    """(name, type, value, unit) of every parameter: the start value, or the override."""
    variables = {v.name: v for v in md.modelVariables}
    unknown = sorted(set(overrides) - {n for n, v in variables.items()
                                       if v.causality == "parameter"})
    if unknown:
        raise ConfigurationError(f"{md.modelName} has no parameter(s) {', '.join(unknown)}.")
    out = []
    for v in md.modelVariables:
        if v.causality != "parameter":
            continue
        value = overrides.get(v.name, v.start)
        if v.type == "Real":
            value = float(value)
        elif v.type == "Integer":
            value = int(value)
        elif v.type == "Boolean":
            value = value if isinstance(value, bool) else str(value).lower() in ("true", "1")
        else:
            value = "" if value is None else str(value)
        out.append((v.name, v.type, value, v.unit if v.type == "Real" else None))
    return out


def _connectors(md, names_by_kind: dict[str, list[str]]):
    variables = {v.name: v for v in md.modelVariables}
    for kind, names in names_by_kind.items():
        for name in names:
            v = variables[name]
            yield name, kind, v.type, v.unit


def write_ssd(spec: LoopSpec, model_descriptions: dict, sources: dict[str, str]) -> bytes:
    """The ``SystemStructure.ssd`` of the loop (``model_descriptions`` by component)."""
    used: dict[str, dict[str, list[str]]] = {c: {"input": [], "output": []} for c in COMPONENTS}
    connections = loop_connections(
        [v.name for v in model_descriptions["controller"].modelVariables
         if v.causality == "input"])
    for a, ca, b, cb in connections:
        used[a]["output"].append(ca)
        used[b]["input"].append(cb)
    for comp, extra in EXTRA_OUTPUTS.items():
        used[comp]["output"].extend(n for n in extra if n not in used[comp]["output"])
    params = _component_parameters(spec)
    elements = [SSDComponent(comp, model_descriptions[comp], sources[comp], used[comp],
                             params[comp]) for comp in COMPONENTS]
    return system_ssd(spec.name, "Adaptive active suspension, closed loop: road -> plant, "
                      "plant sensors -> controller, controller -> input delay -> plant",
                      elements, connections, spec.start_time, spec.stop_time, spec.step)


@dataclass
class SSDComponent:
    """One component of an SSD (:func:`system_ssd`): its FMU's model description, the FMU's
    path in the archive (``resources/X.fmu``), the variables exposed as connectors
    (``{"input": [...], "output": [...]}``) and the overrides of its parameters' start
    values (every parameter is written)."""

    name: str
    model_description: object
    source: str
    connectors: dict[str, list[str]]
    parameters: dict


def system_ssd(name: str, description: str, elements: list[SSDComponent], connections,
               start_time: float, stop_time: float, step: float) -> bytes:
    """An SSP 1.0 ``SystemStructure.ssd``: the components in order, each with its
    connectors and one inline parameter set :data:`PARAMETER_SET` of every parameter, the
    ``connections`` ``(start component, connector, end component, connector)``, the units,
    and the default experiment with the fixed step (an OSP annotation)."""
    _register_namespaces()
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"name": name, "version": "1.0",
                       "generationTool": "ft-suspension-cosim (cosim export-ssp)"})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": name,
                                                       "description": description})
    nodes = ET.SubElement(system, _q("ssd", "Elements"))
    units: dict[str, object] = {}
    for comp in elements:
        md = comp.model_description
        el = ET.SubElement(nodes, _q("ssd", "Component"), {
            "name": comp.name, "type": "application/x-fmu-sharedlibrary",
            "source": comp.source})
        conns = ET.SubElement(el, _q("ssd", "Connectors"))
        for cname, kind, type_, unit in _connectors(md, comp.connectors):
            c = ET.SubElement(conns, _q("ssd", "Connector"), {"name": cname, "kind": kind})
            ET.SubElement(c, _q("ssc", type_), {"unit": unit} if unit else {})
            if unit:
                units[unit] = md
        bindings = ET.SubElement(el, _q("ssd", "ParameterBindings"))
        binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
        values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
        pset = ET.SubElement(values, _q("ssv", "ParameterSet"),
                             {"version": "1.0", "name": PARAMETER_SET})
        plist = ET.SubElement(pset, _q("ssv", "Parameters"))
        for pname, type_, value, _unit in _parameter_values(md, comp.parameters):
            p = ET.SubElement(plist, _q("ssv", "Parameter"), {"name": pname})
            ET.SubElement(p, _q("ssv", type_), {"value": xml_value(value)})
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for a, ca, b, cb in connections:
        ET.SubElement(conns, _q("ssd", "Connection"), {
            "startElement": a, "startConnector": ca, "endElement": b, "endConnector": cb})
    if units:
        unit_node = ET.SubElement(root, _q("ssd", "Units"))
        for unit in sorted(units):
            u = ET.SubElement(unit_node, _q("ssc", "Unit"), {"name": unit})
            ET.SubElement(u, _q("ssc", "BaseUnit"),
                          {k: str(e) for k, e in UNIT_BASE_EXPONENTS.get(unit, {}).items()})
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"), {
        "startTime": xml_value(float(start_time)), "stopTime": xml_value(float(stop_time))})
    annotations = ET.SubElement(experiment, _q("ssd", "Annotations"))
    annotation = ET.SubElement(annotations, _q("ssc", "Annotation"),
                               {"type": "com.opensimulationplatform"})
    algorithm = ET.SubElement(annotation, _q("osp", "Algorithm"))
    ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"),
                  {"baseStepSize": xml_value(float(step))})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _add_to_fmu(fmu: Path, member: str, data: bytes) -> None:
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(member, data)


def road_table_csv(times, heights) -> bytes:
    """The table in the format :func:`fmu_road.road_profile.read_time_table` reads."""
    lines = ["time [s],height [m]"]
    lines += [f"{t!r},{z!r}" for t, z in zip(map(float, times), map(float, heights))]
    return ("\n".join(lines) + "\n").encode()


def export_ssp(path: str | Path, spec: LoopSpec, fmus: dict[str, Path] | None = None) -> Path:
    """Write the SSP archive of ``spec`` to ``path`` and return it.

    ``fmus`` maps model identifiers to built FMUs; missing ones are built from
    source into a temporary folder.
    """

    path = ssp_path(path)
    fmus = dict(fmus or {})
    with tempfile.TemporaryDirectory(prefix="cosim_ssp_") as tmp:
        tmp = Path(tmp)
        staged: dict[str, Path] = {}
        for comp, model in components(spec).items():
            src = fmus.get(model) or build_fmu(model, tmp / "build")
            dst = tmp / "resources" / f"{model}.fmu"
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            staged[comp] = dst
        if spec.road_table is not None:
            _add_to_fmu(staged["road"], f"resources/{ROAD_TABLE}", road_table_csv(*spec.road_table))
        return pack_ssp(path, staged, lambda mds, sources: write_ssd(spec, mds, sources))


# -- reading an exported SSP back (for importers that ignore the SSD's bindings) ------------
def read_parameter_sets(ssp_path: str | Path, name: str = PARAMETER_SET) -> dict[str, dict]:
    """``{component: {parameter: typed value}}`` of the named inline parameter sets."""
    with zipfile.ZipFile(ssp_path) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    out: dict[str, dict] = {}
    for comp in root.iter(_q("ssd", "Component")):
        values = out.setdefault(comp.get("name"), {})
        for pset in comp.iter(_q("ssv", "ParameterSet")):
            if pset.get("name") == name:
                values.update(_typed_parameters(pset))
    return out


def _typed_parameters(pset: ET.Element) -> dict:
    """``{parameter: value}`` of an ``ssv:ParameterSet``, each value typed by its element
    (Real float, Integer int, Boolean bool, String str)."""
    values = {}
    for p in pset.iter(_q("ssv", "Parameter")):
        (typed,) = [child for child in p if child.tag.startswith("{" + NS["ssv"])]
        type_ = typed.tag.split("}", 1)[1]
        text = typed.get("value")
        values[p.get("name")] = (float(text) if type_ == "Real" else
                                 int(text) if type_ == "Integer" else
                                 text == "true" if type_ == "Boolean" else text)
    return values


# -- parameter set files (.ssv) ------------------------------------------------------------
def _ssv_type(value) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    return "Real" if isinstance(value, float) else "String"


def write_ssv(path: str | Path, parameters: dict, name: str, description: str = "") -> Path:
    """Write ``parameters`` (``{name: value}``; float Real, int Integer, bool Boolean, str
    String) as an SSP 1.0 parameter set file (``.ssv``, SystemStructureParameterValues),
    with ``description`` (e.g. the command that made it) as its description attribute;
    return the path.
    Reals are written in their shortest round-trip form: :func:`read_ssv` gives back the
    same floats."""
    path = Path(path)
    if path.suffix != ".ssv":
        raise ConfigurationError(f"A parameter set file name must end in .ssv, got "
                                 f"{str(path)!r}.")
    _register_namespaces()
    attrs = {"version": "1.0", "name": name, **({"description": description}
                                                 if description else {})}
    root = ET.Element(_q("ssv", "ParameterSet"), attrs)
    plist = ET.SubElement(root, _q("ssv", "Parameters"))
    for key, value in parameters.items():
        p = ET.SubElement(plist, _q("ssv", "Parameter"), {"name": key})
        ET.SubElement(p, _q("ssv", _ssv_type(value)), {"value": xml_value(value)})
    ET.indent(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n")
    return path


def read_ssv(path: str | Path) -> dict:
    """``{parameter: typed value}`` of an SSP parameter set file (``.ssv``), such as
    ``cosim tune`` writes (``examples/ft_tuned.ssv``): the values to give a controller
    (``cosim run --set``, ``export-ssp --parameters``, ``RunPoint(parameters=...)``)."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ConfigurationError(f"Cannot read the parameter set {str(path)!r}: {exc}") from exc
    if root.tag != _q("ssv", "ParameterSet"):
        raise ConfigurationError(f"{str(path)!r} is not an SSP parameter set (its root is "
                                 f"{root.tag!r}, not ssv:ParameterSet).")
    try:
        return _typed_parameters(root)
    except (ValueError, TypeError) as exc:
        raise ConfigurationError(f"The parameter set {str(path)!r} has a malformed "
                                 f"parameter: {exc}") from exc
