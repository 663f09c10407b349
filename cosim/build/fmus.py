"""Building the project's FMUs from source with pythonfmu, and making each a safe guest in
other people's processes.

After ``pythonfmu build`` every archive is finished in four steps:

* its model description is completed from the slave's variable table (units, ranges,
  output dependencies, initial unknowns, capability flags: :mod:`cosim.build.
  model_description`);
* the numpy location of this Python is recorded in it (:mod:`cosim.build.host_paths`),
  so a non-Python host needs no ``PYTHONPATH``;
* pythonfmu's native library gets the exit fix (:mod:`cosim.build.exit_fix`): no touch
  of freed memory when the host process exits;
* its Python code moves under names unique to its content (:mod:`cosim.build.isolation`),
  so it runs its own code whatever else the host process has loaded, and its GUID is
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

from pythonfmu.builder import FmuBuilder

from cosim.build import exit_fix, isolation
from cosim.build.archive import read_archive, write_archive
from cosim.build.host_paths import embed_python_paths
from cosim.build.model_description import complete_model_description
from cosim.errors import ConfigurationError

logger = logging.getLogger(__name__)

#: The folder of a package that holds its C (cosim.build.native); not bundled here.
NATIVE_FOLDER = "native"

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
    "BaselineController": _source("BaselineController", "fmu_baseline.baseline_controller_slave",
                                  "fmu_baseline", variable_step=False),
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
    (:func:`cosim.build.host_paths.embed_python_paths`); ``exit_fix=False`` leaves
    pythonfmu's native library as it ships (only to show what the fix prevents);
    ``source_root`` is where the bundled packages are taken from (default: the
    installed packages).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosim_build_") as tmp:
        # Copy each bundled package without caches, so the archive holds source only.
        staged = []
        for pkg in source.packages:
            dst = Path(tmp) / pkg
            src = Path(source_root) / pkg if source_root is not None else package_dir(pkg)
            # The C of the native flavour (package/native) stays out of the pythonfmu FMU.
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc",
                                                                    NATIVE_FOLDER))
            staged.append(dst)
        path = FmuBuilder.build_FMU(script, dest=out_dir, project_files=staged)
    # pythonfmu leaves the script's folder on sys.path; take it off again.
    while str(script.parent) in sys.path:
        sys.path.remove(str(script.parent))
    path = Path(path)
    complete_model_description(path, slave_class.VARIABLES, source)
    if embed_paths:
        embed_python_paths(path)  # a non-Python host then needs no PYTHONPATH
    if exit_fix:
        patch_native_libraries(path)
    prefix = isolation.isolate(path)
    logger.info("built %s (modules under %s)", path, prefix)
    return path


def patch_native_libraries(fmu_path: Path) -> None:
    """Apply :func:`cosim.build.exit_fix.patch_exit_handler` to the FMU's Linux binaries."""
    entries = read_archive(fmu_path)
    for name, data in entries.items():
        if name.startswith("binaries/linux64/") and name.endswith(".so"):
            entries[name] = exit_fix.patch_exit_handler(data, f"{fmu_path.name}:{name}")
    write_archive(fmu_path, entries)


def build_all(out_dir: str | Path = "build/fmus") -> dict[str, Path]:
    """Build every FMU of the project; return ``{model_identifier: path}``."""
    return {name: build_fmu(name, out_dir) for name in FMU_SOURCES}




