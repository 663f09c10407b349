"""Build the project's FMUs from source with pythonfmu, then complete their
model descriptions.

pythonfmu 0.7.0 writes a model description that fails
``fmpy.validation.validate_fmu`` (no ``<InitialUnknowns>``, no output
``dependencies``) and cannot express units or ranges. After building, the
``modelDescription.xml`` inside the archive is rewritten from the slave's
own variable table (:class:`fmu_common.slave.Variable`):

* ``<UnitDefinitions>`` with the SI base-unit exponents of every unit used,
  and ``unit``/``min``/``max`` on each ``Real``;
* ``<Outputs>`` with their true ``dependencies`` (empty: no direct
  feedthrough) and ``<InitialUnknowns>`` listing every output;
* a ``<DefaultExperiment>`` and the capability flags of the FMU.

Then the archive is made a safe guest in other people's processes:

* the numpy location of this Python is recorded in it (:func:`cosim.host_support.
  embed_python_paths`), so a non-Python host needs no ``PYTHONPATH``;
* pythonfmu's native library gets the exit fix (:mod:`cosim.exit_fix`): no touch of
  freed memory when the host process exits;
* its Python code moves under names unique to its content (:mod:`cosim.isolation`), so
  it runs its own code whatever else the host process has loaded, and its GUID is
  derived from the same content digest.
"""

from __future__ import annotations

import importlib
import logging
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from . import exit_fix, isolation
from .errors import ConfigurationError
from .fmu_archive import read_archive, write_archive

logger = logging.getLogger(__name__)

#: SI base-unit exponents (kg, m, s) of every unit the project's FMUs use.
UNIT_BASE_EXPONENTS: dict[str, dict[str, int]] = {
    "1": {},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s3": {"m": 1, "s": -3},
    "m/s4": {"m": 1, "s": -4},
    "1/s2": {"s": -2},
    "s3/m": {"m": -1, "s": 3},
    "m2/s4": {"m": 2, "s": -4},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N/m": {"kg": 1, "s": -2},
    "N/m3": {"kg": 1, "m": -2, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
}


@dataclass(frozen=True)
class FmuSource:
    """Where an FMU's slave lives and what it bundles."""

    model_identifier: str
    module: str
    """Importable module of the slave script (its file is handed to pythonfmu)."""
    packages: tuple[str, ...]
    """Project packages bundled under ``resources/``."""
    capabilities: dict[str, bool] = field(default_factory=dict)
    default_experiment: dict[str, str] = field(default_factory=dict)


def _source(identifier: str, module: str, package: str, variable_step: bool) -> FmuSource:
    """A project FMU: its own package plus fmu_common; full state support; 5 s at 1 ms."""
    return FmuSource(
        model_identifier=identifier, module=module, packages=(package, "fmu_common"),
        capabilities={"canHandleVariableCommunicationStepSize": variable_step,
                      "canGetAndSetFMUstate": True, "canSerializeFMUstate": True},
        default_experiment={"startTime": "0", "stopTime": "5", "stepSize": "0.001"})


#: The project's FMUs. Only the plant sub-steps to any communication step; the others
#: hold fixed-step discrete state and refuse another step size.
FMU_SOURCES: dict[str, FmuSource] = {
    "QuarterCarPlant": _source("QuarterCarPlant", "fmu_plant.quarter_car_plant_slave",
                               "fmu_plant", variable_step=True),
    "SuspensionController": _source("SuspensionController",
                                    "fmu_controller.suspension_controller_slave",
                                    "fmu_controller", variable_step=False),
    "RoadPlayer": _source("RoadPlayer", "fmu_road.road_player_slave", "fmu_road",
                          variable_step=False),
    "InputDelay": _source("InputDelay", "fmu_delay.input_delay_slave", "fmu_delay",
                          variable_step=False),
}


def package_dir(name: str) -> Path:
    """The folder of the installed package ``name`` (what a build bundles by default)."""
    return Path(importlib.import_module(name).__file__).resolve().parent


def build_fmu(name: str, out_dir: str | Path = "build/fmus",
              source_root: str | Path | None = None) -> Path:
    """Build one FMU by model identifier into ``out_dir`` and return its path.

    ``source_root`` is a folder holding the FMU's packages (``fmu_common``,
    ``fmu_controller`` ...) to bundle instead of the installed ones, e.g. a modified
    copy; the FMU's interface (its variable table) is the installed one's.
    """
    if name not in FMU_SOURCES:
        raise ConfigurationError(
            f"Unknown FMU {name!r}; the project builds {', '.join(sorted(FMU_SOURCES))}.")
    source = FMU_SOURCES[name]
    module = importlib.import_module(source.module)
    script = Path(module.__file__).resolve()
    if source_root is not None:
        package, stem = source.module.rsplit(".", 1)
        script = Path(source_root) / package.replace(".", "/") / f"{stem}.py"
    return build_script(script, getattr(module, source.model_identifier), source, out_dir,
                        source_root=source_root)


def build_script(script: Path, slave_class, source: FmuSource, out_dir: str | Path,
                 embed_paths: bool = True, exit_fix: bool = True,
                 source_root: str | Path | None = None) -> Path:
    """Build the slave ``slave_class`` defined in ``script``, bundling ``source.packages``.

    Used for the project's FMUs and for test-only FMUs built from other scripts.
    ``embed_paths`` records where this Python finds numpy inside the FMU
    (:func:`cosim.host_support.embed_python_paths`); ``exit_fix=False`` leaves
    pythonfmu's native library as it ships (only to show what the fix prevents);
    ``source_root`` is where the bundled packages are taken from (default: the
    installed packages).
    """
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosim_build_") as tmp:
        # Copy each bundled package without caches, so the archive holds source only.
        staged = []
        for pkg in source.packages:
            dst = Path(tmp) / pkg
            src = Path(source_root) / pkg if source_root is not None else package_dir(pkg)
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            staged.append(dst)
        path = FmuBuilder.build_FMU(script, dest=out_dir, project_files=staged)
    # pythonfmu leaves the script's folder on sys.path; take it off again.
    while str(script.parent) in sys.path:
        sys.path.remove(str(script.parent))
    path = Path(path)
    complete_model_description(path, slave_class.VARIABLES, source)
    if embed_paths:
        from .host_support import embed_python_paths

        embed_python_paths(path)  # a non-Python host then needs no PYTHONPATH
    if exit_fix:
        patch_native_libraries(path)
    prefix = isolation.isolate(path)
    logger.info("built %s (modules under %s)", path, prefix)
    return path


def patch_native_libraries(fmu_path: Path) -> None:
    """Apply :func:`cosim.exit_fix.patch_exit_handler` to the FMU's Linux binaries."""
    entries = read_archive(fmu_path)
    for name, data in entries.items():
        if name.startswith("binaries/linux64/") and name.endswith(".so"):
            entries[name] = exit_fix.patch_exit_handler(data, f"{fmu_path.name}:{name}")
    write_archive(fmu_path, entries)


def build_all(out_dir: str | Path = "build/fmus") -> dict[str, Path]:
    """Build every FMU of the project; return ``{model_identifier: path}``."""
    return {name: build_fmu(name, out_dir) for name in FMU_SOURCES}


def _fmt(value: float) -> str:
    return f"{value:.16g}"


def complete_model_description(fmu_path: Path, variables, source: FmuSource) -> None:
    """Rewrite ``modelDescription.xml`` inside ``fmu_path`` (see the module docstring)."""
    entries = read_archive(fmu_path)
    root = ET.fromstring(entries["modelDescription.xml"])
    by_name = {v.name: v for v in variables}

    cs = root.find("CoSimulation")
    for flag, value in source.capabilities.items():
        cs.set(flag, str(value).lower())

    units = sorted({v.unit for v in variables if v.unit})
    unknown = [u for u in units if u not in UNIT_BASE_EXPONENTS]
    if unknown:
        raise ConfigurationError(f"Units {unknown} have no entry in UNIT_BASE_EXPONENTS.")
    if units:  # the schema requires at least one Unit in UnitDefinitions
        unit_defs = ET.Element("UnitDefinitions")
        for unit in units:
            ET.SubElement(ET.SubElement(unit_defs, "Unit", name=unit), "BaseUnit",
                          {k: str(e) for k, e in UNIT_BASE_EXPONENTS[unit].items()})
        root.insert(list(root).index(cs) + 1, unit_defs)

    old = root.find("DefaultExperiment")
    if old is not None:
        root.remove(old)
    if source.default_experiment:
        model_vars = root.find("ModelVariables")
        root.insert(list(root).index(model_vars),
                    ET.Element("DefaultExperiment", source.default_experiment))

    index_of = {}
    for i, sv in enumerate(root.find("ModelVariables"), start=1):
        var = by_name[sv.get("name")]
        index_of[var.name] = i
        sv.set("description", var.description)
        if var.type in ("Real", "Integer"):
            node = sv.find(var.type)
            for attr, value in (("unit", var.unit), ("min", var.min), ("max", var.max)):
                if value is None or (attr == "unit" and var.type != "Real"):
                    continue
                text = value if attr == "unit" else (
                    _fmt(value) if var.type == "Real" else str(int(value)))
                node.set(attr, text)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [v for v in variables if v.causality == "output"]
    if outputs:
        out_node = ET.SubElement(structure, "Outputs")
        init_node = ET.SubElement(structure, "InitialUnknowns")
        for var in sorted(outputs, key=lambda v: index_of[v.name]):
            deps = " ".join(str(index_of[d]) for d in var.depends_on)
            ET.SubElement(out_node, "Unknown", index=str(index_of[var.name]), dependencies=deps)
            ET.SubElement(init_node, "Unknown", index=str(index_of[var.name]))

    ET.indent(root)
    entries["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    write_archive(fmu_path, entries)
