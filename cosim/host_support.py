r"""What a non-Python FMI host needs to run the project's FMUs: ``cosim host-env FMU``.

A pythonfmu FMU holds no interpreter. Its ``binaries/linux64/<id>.so`` calls the
Python C API but does not link libpython: the host process must already have a
shared libpython loaded *with global symbols*, and the embedded interpreter must
find the third-party packages the slave imports (numpy; pythonfmu itself and the
project's packages are bundled under ``resources/``).

* Python hosts (fmpy, libcosimpy, ecospy, run by a Python with numpy) need nothing.
* A C/C++ host needs ``LD_PRELOAD=<libpython>`` (else ``undefined symbol:
  _Py_NoneStruct`` at ``dlopen``), and ``PYTHONPATH`` when the packages live where
  the embedded interpreter does not look (a virtual environment, a user site).
  :func:`host_env` works out both for this installation; :func:`embed_python_paths`
  makes the second unnecessary by recording the build interpreter's package folders
  in the FMU, which the slave appends to ``sys.path`` when it is imported.
* :func:`make_standalone` (optional, needs ``cc`` and ``patchelf``) removes the first:
  the FMU's binary then needs libpython itself, plus a ten-line helper library whose
  constructor re-opens the already-loaded libpython with ``RTLD_GLOBAL``.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass, field
from importlib import util as importlib_util
from pathlib import Path

from .errors import ConfigurationError, CosimError
from .fmu_archive import read_archive, write_archive

#: Name of the helper library that promotes libpython to the global scope.
PYGLOBAL_LIBRARY = "libftsc_pyglobal.so"

_PYGLOBAL_SOURCE = r"""
/* Added by cosim.host_support.make_standalone. The FMU binary needs libpython (DT_NEEDED),
 * but a library loaded as a dependency of a dlopen(RTLD_LOCAL)'ed FMU is not in the global
 * scope, and Python's extension modules (math, numpy) resolve PyFloat_Type & co. there.
 * Re-opening it with RTLD_NOLOAD | RTLD_GLOBAL promotes the copy already loaded. */
#include <dlfcn.h>
__attribute__((constructor)) static void ftsc_promote_libpython(void) {
    dlopen("@SONAME@", RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
}
"""


def _helper_module(model_identifier: str) -> str:
    return f"_ftsc_host_paths_{model_identifier}"


@dataclass
class HostEnvironment:
    """What a non-Python host needs for one FMU on this installation."""

    fmu: Path
    model_identifier: str
    python: str
    python_version: str
    libpython: Path | None
    third_party: dict[str, str | None] = field(default_factory=dict)
    """Top-level modules the FMU imports that it does not bundle -> their folder here."""
    pythonpath: list[str] = field(default_factory=list)
    embedded_paths: list[str] | None = None
    standalone: bool = False
    problems: list[str] = field(default_factory=list)

    def variables(self) -> dict[str, str]:
        """Environment variables to set (empty when none is needed)."""
        out = {}
        if self.libpython is not None and not self.standalone:
            out["LD_PRELOAD"] = str(self.libpython)
        if self.pythonpath:
            out["PYTHONPATH"] = os.pathsep.join(self.pythonpath)
        return out

    def text(self) -> str:
        """Shell lines (``eval "$(cosim host-env FMU)"``) with comments saying why."""
        lines = [f"# {self.fmu.name} ({self.model_identifier}) in a non-Python FMI host, with "
                 f"Python {self.python_version} ({self.python})"]
        for problem in self.problems:
            lines.append(f"# PROBLEM: {problem}")
        if self.standalone:
            lines.append("# LD_PRELOAD: not needed (the binary loads libpython itself: "
                         "cosim.host_support.make_standalone)")
        elif self.libpython is not None:
            lines.append("# libpython must be loaded with global symbols before the FMU:")
            lines.append(f"export LD_PRELOAD={_quote(str(self.libpython))}")
        found = ", ".join(f"{m} in {d}" for m, d in self.third_party.items() if d) or "none"
        if self.pythonpath:
            lines.append(f"# the embedded interpreter does not look where these packages are "
                         f"({found}):")
            lines.append(f"export PYTHONPATH={_quote(os.pathsep.join(self.pythonpath))}")
        elif self.embedded_paths:
            lines.append(f"# PYTHONPATH: not needed (the FMU appends "
                         f"{', '.join(self.embedded_paths)} to sys.path itself)")
        else:
            lines.append(f"# PYTHONPATH: not needed ({found}: on the embedded interpreter's "
                         f"default path)")
        lines.append("# Python hosts (fmpy, libcosimpy, ecospy) on this interpreter need neither.")
        return "\n".join(lines) + "\n"


def _quote(text: str) -> str:
    return text if all(c.isalnum() or c in "/._-:+=@%," for c in text) else "'" + text.replace(
        "'", "'\\''") + "'"


def libpython_path() -> Path | None:
    """The shared libpython of the running interpreter, or None (a static build)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), Path(sys.base_prefix) / "lib"):
        if folder and (Path(folder) / name).exists():
            return Path(folder) / name
    return None


def _default_site_dirs() -> set[str]:
    """Folders on the path of an interpreter embedded from this installation's libpython:
    the base installation's own folders, not a virtual environment's."""
    base = sys.base_prefix
    dirs = set()
    for scheme_path in ("stdlib", "platstdlib", "purelib", "platlib"):
        try:
            dirs.add(os.path.realpath(sysconfig.get_path(
                scheme_path, vars={"base": base, "platbase": base, "installed_base": base,
                                   "installed_platbase": base})))
        except KeyError:
            pass
    if site.ENABLE_USER_SITE and os.path.isdir(site.getusersitepackages()):
        dirs.add(os.path.realpath(site.getusersitepackages()))
    return dirs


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


def _module_folder(module: str) -> str | None:
    spec = importlib_util.find_spec(module)
    if spec is None or spec.origin is None:
        return None
    origin = Path(spec.origin)
    top = origin.parent.parent if spec.submodule_search_locations else origin.parent
    return str(top)


def _embedded_paths(fmu_path: Path, model_identifier: str) -> list[str] | None:
    with zipfile.ZipFile(fmu_path) as zf:
        member = f"resources/{_helper_module(model_identifier)}.json"
        if member not in zf.namelist():
            return None
        record = json.loads(zf.read(member))
    if tuple(record["python"]) != tuple(sys.version_info[:2]):
        return None
    return [p for p in record["paths"] if os.path.isdir(p)]


def _model_identifier(fmu_path: Path) -> str:
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    if md.coSimulation is None:
        raise ConfigurationError(f"{fmu_path} is not a co-simulation FMU.")
    return md.coSimulation.modelIdentifier


def is_standalone(fmu_path: str | Path) -> bool:
    with zipfile.ZipFile(fmu_path) as zf:
        return f"binaries/linux64/{PYGLOBAL_LIBRARY}" in zf.namelist()


def host_env(fmu_path: str | Path) -> HostEnvironment:
    """What a C/C++ FMI host needs to run ``fmu_path`` with this Python installation."""
    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        raise ConfigurationError(f"FMU file {str(fmu_path)!r} does not exist.")
    model = _model_identifier(fmu_path)
    env = HostEnvironment(fmu=fmu_path, model_identifier=model, python=sys.executable,
                          python_version=sysconfig.get_python_version() + "."
                          + str(sys.version_info.micro), libpython=libpython_path(),
                          standalone=is_standalone(fmu_path))
    if env.libpython is None:
        env.problems.append("this Python has no shared libpython (it was built without "
                            "--enable-shared), so no non-Python host can run a pythonfmu FMU "
                            "with it; use a Python with libpython3.x.so")
    env.embedded_paths = _embedded_paths(fmu_path, model)
    defaults = _default_site_dirs()
    for module in third_party_imports(fmu_path):
        folder = _module_folder(module)
        env.third_party[module] = folder
        if folder is None:
            env.problems.append(f"the FMU imports {module}, which this Python cannot import; "
                                f"pip install {module}")
            continue
        covered = os.path.realpath(folder) in defaults or (
            env.embedded_paths is not None and folder in env.embedded_paths)
        if not covered and folder not in env.pythonpath:
            env.pythonpath.append(folder)
    return env


# -- build-time help -------------------------------------------------------------------------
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
    from .isolation import build_prefix

    if build_prefix(fmu_path) is not None:
        raise ConfigurationError(f"{fmu_path.name} is isolated already; record the package "
                                 f"paths before isolating it (cosim.build does).")
    model = _model_identifier(fmu_path)
    helper = _helper_module(model)
    paths = []
    for module in third_party_imports(fmu_path):
        folder = _module_folder(module)
        if folder is None:
            raise ConfigurationError(f"{fmu_path.name} imports {module}, which the building "
                                     f"Python cannot import.")
        if folder not in paths:
            paths.append(folder)
    record = {"python": list(sys.version_info[:2]), "paths": paths,
              "modules": third_party_imports(fmu_path)}
    code = (
        f'"""Added by cosim.host_support.embed_python_paths when {model}.fmu was built: the\n'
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
    marker = f"import {helper}  # added by cosim.host_support.embed_python_paths"
    if marker not in source:
        entries[script] = _insert_after_future(source, marker).encode()
    entries[f"resources/{helper}.py"] = code.encode()
    entries[f"resources/{helper}.json"] = json.dumps(record, indent=1).encode()
    write_archive(fmu_path, entries)
    return paths


def standalone_tools() -> str | None:
    """None if :func:`make_standalone` can run here, else what is missing."""
    missing = [tool for tool in ("cc", "patchelf") if shutil.which(tool) is None]
    if missing:
        return f"{' and '.join(missing)} not found (apt-get install {' '.join(missing)})"
    if libpython_path() is None:
        return "this Python has no shared libpython"
    return None


def make_standalone(fmu_path: str | Path) -> Path:
    """Make the FMU load in a C host with no environment variable (Linux, optional).

    Compiles :data:`PYGLOBAL_LIBRARY` into ``binaries/linux64/`` and patches the FMU's
    binary to need libpython and that helper, with an rpath of ``$ORIGIN`` and this
    Python's ``lib/`` folder. Ties the FMU to this installation's libpython.
    """
    fmu_path = Path(fmu_path)
    why = standalone_tools()
    if why:
        raise CosimError(f"Cannot make {fmu_path.name} standalone: {why}.")
    model = _model_identifier(fmu_path)
    lib = libpython_path()
    entries = read_archive(fmu_path)
    binary = f"binaries/linux64/{model}.so"
    with tempfile.TemporaryDirectory(prefix="ftsc_standalone_") as tmp:
        tmp = Path(tmp)
        src = tmp / "pyglobal.c"
        src.write_text(_PYGLOBAL_SOURCE.replace("@SONAME@", lib.name))
        helper = tmp / PYGLOBAL_LIBRARY
        _run(["cc", "-shared", "-fPIC", "-O2", "-o", str(helper), str(src), "-ldl"])
        so = tmp / f"{model}.so"
        so.write_bytes(entries[binary])
        _run(["patchelf", "--add-needed", PYGLOBAL_LIBRARY, str(so)])
        _run(["patchelf", "--add-needed", lib.name, str(so)])
        _run(["patchelf", "--set-rpath", f"$ORIGIN:{lib.parent}", str(so)])
        entries[binary] = so.read_bytes()
        entries[f"binaries/linux64/{PYGLOBAL_LIBRARY}"] = helper.read_bytes()
    write_archive(fmu_path, entries)
    return fmu_path


def _run(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CosimError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()}")


# -- command line --------------------------------------------------------------------------
def cmd_host_env(args) -> int:
    env = host_env(args.fmu)
    if args.json:
        print(json.dumps({"fmu": str(env.fmu), "model_identifier": env.model_identifier,
                          "python": env.python, "python_version": env.python_version,
                          "libpython": str(env.libpython) if env.libpython else None,
                          "third_party": env.third_party, "environment": env.variables(),
                          "standalone": env.standalone, "problems": env.problems}, indent=2))
    else:
        print(env.text(), end="")
    return 1 if env.problems else 0


def register(subparsers) -> dict:
    """Add ``host-env`` to the ``cosim`` sub-commands; return ``{name: handler}``."""
    p = subparsers.add_parser(
        "host-env", help="print what a non-Python FMI host needs to run an FMU here",
        description="Print the environment (LD_PRELOAD, PYTHONPATH) a C/C++ FMI host needs to "
                    "run a pythonfmu FMU with this Python installation, as shell lines: "
                    "eval \"$(cosim host-env FMU)\".")
    p.add_argument("fmu", help="the .fmu file")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    return {"host-env": cmd_host_env}
