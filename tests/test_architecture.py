"""The shape of the code, checked on its source.

* No import cycle between the project's modules, counting imports inside functions. An
  import statement is an edge to the module it names: ``from pkg import sub`` to the
  submodule ``pkg.sub`` when there is one, else to ``pkg`` (its ``__init__``).
* Library modules import what they need at the top; the command line (``cosim.cli``)
  imports libraries, never the reverse.
* An FMU package imports only itself, ``fmu_common`` and third-party packages: the FMU
  bundles exactly those (``cosim.build.fmus.FMU_SOURCES``, ``cosim.build.vehicle.
  VEHICLE_SOURCES``), never ``cosim``.
* No source file over 450 lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

from support.paths import PACKAGES, REPO, project_files

from cosim.build import FMU_SOURCES
from cosim.build.vehicle import VEHICLE_SOURCES

PROJECT = PACKAGES
MAX_LINES = 450
#: The command line: the `cosim` package entry point and cosim.cli.
CLI = ("cosim.cli", "cosim.__main__")


def _modules() -> dict[str, Path]:
    out = {}
    for root in PROJECT:
        for path in sorted((REPO / root).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = path.relative_to(REPO).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = _modules()


def _target(name: str) -> str | None:
    """The project module ``name`` denotes (its longest existing prefix), or None."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        candidate = ".".join(parts[:i])
        if candidate in MODULES:
            return candidate
    return None


def _imports(module: str, path: Path):
    """``(target, line, at module level)`` of every import of a project module."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    top = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                     for a in node.names]
        else:
            continue
        for name in names:
            target = _target(name)
            if target is not None and target != module:
                yield target, node.lineno, id(node) in top


def _graph() -> dict[str, set[str]]:
    return {m: {t for t, _, _ in _imports(m, p)} for m, p in MODULES.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_walk_sees_the_modules_and_their_imports():
    graph = _graph()
    assert len(MODULES) > 60
    assert "cosim.engine.wired_master" in graph["cosim.engine.point"]
    assert "cosim.roads.iso8608" in graph["cosim.roads.paper"]  # `from cosim.roads import iso8608`
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle_between_the_projects_modules():
    assert _cycles(_graph()) == []


def test_libraries_import_at_the_top_and_never_the_command_line():
    inside, upward = [], []
    for module, path in MODULES.items():
        for target, line, at_top in _imports(module, path):
            if not at_top:
                inside.append(f"{path.relative_to(REPO)}:{line} imports {target}")
            if target.startswith("cosim.cli") and not module.startswith(CLI):
                upward.append(f"{path.relative_to(REPO)}:{line} imports {target}")
    assert inside == []
    assert upward == []


def test_an_fmu_package_imports_only_what_its_fmu_bundles():
    problems = []
    bundles = {source.packages[0]: set(source.packages)
               for source in (*FMU_SOURCES.values(), *VEHICLE_SOURCES.values())}
    bundles["fmu_common"] = {"fmu_common"}
    for module, path in MODULES.items():
        package = module.split(".")[0]
        if package not in bundles:
            continue
        for target, line, _ in _imports(module, path):
            if target.split(".")[0] not in bundles[package]:
                problems.append(f"{path.relative_to(REPO)}:{line} imports {target}")
    assert problems == []


def test_no_source_file_is_over_450_lines():
    long = []
    for path in project_files("*.py"):
        n = len(path.read_text().splitlines())
        if n > MAX_LINES:
            long.append(f"{path.relative_to(REPO)}: {n} lines")
    assert long == []


def test_the_tree_walk_sees_the_project_files_only(tmp_path):
    """A virtual environment, a build output or any other folder a user keeps inside the
    checkout is not the project's: the walks of these tests never enter it."""
    for name in (".venv/lib/site.py", "venv/lib/site.py", "build/fmus/x.py", "out/run.py",
                 "cosim/__pycache__/x.py", "cosim/engine/loop.py", "tests/test_x.py", "setup.py"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("")
    found = [p.relative_to(tmp_path).as_posix() for p in project_files("*.py", tmp_path)]
    assert found == ["cosim/engine/loop.py", "setup.py", "tests/test_x.py"]


def test_pytest_collects_every_test_folder():
    """No folder of tests/ matches pytest's norecursedirs (its default skips ``build``,
    which would silently drop tests/build from the suite)."""
    import fnmatch
    import tomllib

    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["pytest"]
    patterns = config["ini_options"]["norecursedirs"]
    folders = {folder.name for test in (REPO / "tests").rglob("test_*.py")
               for folder in test.relative_to(REPO / "tests").parents if folder.name}
    skipped = sorted(f for f in folders if any(fnmatch.fnmatch(f, pat) for pat in patterns))
    assert "build" in folders and skipped == []
