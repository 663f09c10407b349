"""Where the FMU finds the Python packages it does not bundle (numpy): recorded at build
time, so that a non-Python host needs no ``PYTHONPATH``.

:func:`embed_python_paths` records the folders where the building interpreter finds the
FMU's third-party packages, inside the FMU; the slave script imports a small helper that
*appends* them to ``sys.path`` when they exist and the Python version matches.
"""

from __future__ import annotations

import ast
import json
import os
import sys
import zipfile
from importlib import util as importlib_util
from pathlib import Path

from fmpy import read_model_description

from cosim.build.archive import read_archive, write_archive
from cosim.build.isolation import build_prefix
from cosim.errors import ConfigurationError


def helper_module(model_identifier: str) -> str:
    return f"_ftsc_host_paths_{model_identifier}"

def third_party_imports(fmu_path: str | Path) -> list[str]:
    """Top-level modules the FMU's Python sources import that are neither bundled nor in the
    standard library (for the project's FMUs: numpy)."""
    bundled, imported = set(), set()
    with zipfile.ZipFile(fmu_path) as zf:
        for name in zf.namelist():
            if not (name.startswith("resources/") and name.endswith(".py")):
                continue
            rel = name[len("resources/"):]
            bundled.add(rel.split("/", 1)[0].removesuffix(".py"))
            if rel.split("/", 1)[0] == "pythonfmu":
                continue  # pythonfmu's builder imports are never run by the slave
            try:
                tree = ast.parse(zf.read(name))
            except SyntaxError:
                continue
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    imported.update(a.name.split(".")[0] for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    imported.add(node.module.split(".")[0])
    stdlib = set(sys.stdlib_module_names) | {"__future__"}
    return sorted(imported - bundled - stdlib)

def module_folder(module: str) -> str | None:
    spec = importlib_util.find_spec(module)
    if spec is None or spec.origin is None:
        return None
    origin = Path(spec.origin)
    top = origin.parent.parent if spec.submodule_search_locations else origin.parent
    return str(top)

def embedded_paths(fmu_path: Path, model_identifier: str) -> list[str] | None:
    with zipfile.ZipFile(fmu_path) as zf:
        member = f"resources/{helper_module(model_identifier)}.json"
        if member not in zf.namelist():
            return None
        record = json.loads(zf.read(member))
    if tuple(record["python"]) != tuple(sys.version_info[:2]):
        return None
    return [p for p in record["paths"] if os.path.isdir(p)]

def model_identifier(fmu_path: Path) -> str:
    md = read_model_description(str(fmu_path))
    if md.coSimulation is None:
        raise ConfigurationError(f"{fmu_path} is not a co-simulation FMU.")
    return md.coSimulation.modelIdentifier

def _insert_after_future(source: str, line: str) -> str:
    """``source`` with ``line`` inserted after its docstring and ``from __future__`` imports."""
    tree = ast.parse(source)
    after = 0
    for i, node in enumerate(tree.body):
        is_doc = (i == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
                  and isinstance(node.value.value, str))
        if is_doc or (isinstance(node, ast.ImportFrom) and node.module == "__future__"):
            after = node.end_lineno
        else:
            break
    lines = source.splitlines(keepends=True)
    return "".join(lines[:after] + [line + "\n"] + lines[after:])

def embed_python_paths(fmu_path: str | Path) -> list[str]:
    """Record where this interpreter finds the FMU's third-party packages, inside the FMU.

    Adds ``resources/_ftsc_host_paths_<id>.py`` (and its ``.json`` record) and one
    ``import`` of it at the top of the bundled slave script (``resources/<module>.py``;
    the repository's file is not touched). When the FMU is loaded by an interpreter of
    the same ``major.minor`` version, the helper *appends* the recorded folders that
    exist to ``sys.path``: the host's own packages keep precedence, and on another
    machine the missing folders are skipped. Returns the recorded folders.

    Called by :func:`cosim.build.build_fmu` after the model description is completed::

        from .host_support import embed_python_paths; embed_python_paths(path)
    """
    fmu_path = Path(fmu_path)
    if build_prefix(fmu_path) is not None:
        raise ConfigurationError(f"{fmu_path.name} is isolated already; record the package "
                                 f"paths before isolating it (cosim.build does).")
    model = model_identifier(fmu_path)
    helper = helper_module(model)
    paths = []
    for module in third_party_imports(fmu_path):
        folder = module_folder(module)
        if folder is None:
            raise ConfigurationError(f"{fmu_path.name} imports {module}, which the building "
                                     f"Python cannot import.")
        if folder not in paths:
            paths.append(folder)
    record = {"python": list(sys.version_info[:2]), "paths": paths,
              "modules": third_party_imports(fmu_path)}
    code = (
        f'"""Added by cosim.build.host_paths.embed_python_paths when {model}.fmu was built: the\n'
        f'folders where the building Python found {", ".join(record["modules"]) or "nothing"}.\n'
        f'Appended to sys.path (never prepended) when they exist and the Python version matches,\n'
        f'so that a non-Python host needs no PYTHONPATH."""\n'
        f"import os as _os\nimport sys as _sys\n\n"
        f"_PYTHON = {tuple(record['python'])!r}\n_PATHS = {paths!r}\n\n"
        f"if tuple(_sys.version_info[:2]) == _PYTHON:\n"
        f"    for _p in _PATHS:\n"
        f"        if _os.path.isdir(_p) and _p not in _sys.path:\n"
        f"            _sys.path.append(_p)\n")
    entries = read_archive(fmu_path)
    module = entries["resources/slavemodule.txt"].decode().strip()
    script = f"resources/{module}.py"
    source = entries[script].decode()
    marker = f"import {helper}  # added by cosim.build.host_paths.embed_python_paths"
    if marker not in source:
        entries[script] = _insert_after_future(source, marker).encode()
    entries[f"resources/{helper}.py"] = code.encode()
    entries[f"resources/{helper}.json"] = json.dumps(record, indent=1).encode()
    write_archive(fmu_path, entries)
    return paths
