r"""Build-time isolation of an FMU's Python code: every build imports only its own code.

Why
---
All pythonfmu FMUs in a process share one interpreter and so one ``sys.modules``.
pythonfmu puts the FMU's ``resources/`` first on ``sys.path`` and imports the slave
script by its top-level name; the script imports its packages (``fmu_common``,
``fmu_controller``, the bundled ``pythonfmu``) by top-level name too. Python's module
cache then returns whatever was imported first under that name: a second build of the
same FMU (a tuned and a stock controller, this release and the last) silently runs the
first build's code, and so does an FMU loaded into a host that has imported its own
copy of a package of that name.

What
----
:func:`isolate` rewrites the archive so that every module the FMU brings has a name
unique to its content:

* the build id is the SHA-256 of the archive's entries (model description without its
  ``guid`` and ``generationDateAndTime``); the prefix is ``ftsc_`` and its first 12 hex
  digits, and the model description's ``guid`` is formed from the same digest, so the
  GUID changes exactly when the FMU does;
* every top-level Python package and module under ``resources/`` moves into the package
  ``resources/<prefix>/`` (``fmu_controller`` becomes ``<prefix>.fmu_controller``);
* the slave script becomes ``resources/<prefix>_<script>.py`` and ``slavemodule.txt``
  names it;
* every absolute import of a moved name, in every bundled ``.py`` file, is rewritten to
  the prefixed name (``from fmu_common.slave import X`` becomes
  ``from <prefix>.fmu_common.slave import X``; ``import numpy`` is left alone).
  Relative imports need no change.

Loading the FMU then adds to ``sys.modules`` only names that start with the prefix
(besides the third-party packages it imports, numpy, and the standard library). Two
builds of identical content share the prefix and, harmlessly, their modules; any
difference in content gives another prefix. Data files (``.json``, ``.csv``, ``.txt``)
at the top of ``resources/`` stay where they are. The rewrite changes import lines
only, keeping every line in its place, so tracebacks still point at the right lines.
"""

from __future__ import annotations

import ast
import hashlib
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from cosim.build.archive import read_archive, write_archive
from cosim.errors import ConfigurationError

#: Every build prefix: ``ftsc_`` and 12 hex digits of the content digest.
PREFIX_PATTERN = re.compile(r"^ftsc_[0-9a-f]{12}$")
_RESOURCES = "resources/"
_VOLATILE_ATTRIBUTES = ("guid", "generationDateAndTime")


class IsolationError(ConfigurationError):
    """The FMU's sources use an import form the isolation cannot rewrite."""


def content_digest(entries: dict[str, bytes]) -> str:
    """SHA-256 (hex) of an FMU's entries, the model description without its volatile
    attributes (GUID, generation time)."""
    digest = hashlib.sha256()
    for name in sorted(entries):
        data = entries[name]
        if name == "modelDescription.xml":
            root = ET.fromstring(data)
            for attribute in _VOLATILE_ATTRIBUTES:
                root.attrib.pop(attribute, None)
            data = ET.tostring(root, encoding="UTF-8")
        digest.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return digest.hexdigest()


def build_prefix(fmu_path: str | Path) -> str | None:
    """The prefix of an isolated FMU's modules, or None for an FMU not isolated."""
    with zipfile.ZipFile(fmu_path) as zf:
        module = zf.read(f"{_RESOURCES}slavemodule.txt").decode().strip()
    prefix = module[:17]
    return prefix if PREFIX_PATTERN.match(prefix) and module[17:18] == "_" else None


def _top_level_names(entries: dict[str, bytes], script: str) -> tuple[set[str], list[str]]:
    """Importable top-level names under resources/ (besides the slave script), and the
    entries that move with them."""
    names, moving = set(), []
    python_dirs = {n[len(_RESOURCES):].split("/", 1)[0] for n in entries
                   if n.startswith(_RESOURCES) and n.endswith(".py") and n.count("/") > 1}
    for name in entries:
        if not name.startswith(_RESOURCES):
            continue
        rel = name[len(_RESOURCES):]
        top = rel.split("/", 1)[0]
        if "/" in rel and top in python_dirs:
            names.add(top)
            moving.append(name)
        elif "/" not in rel and rel.endswith(".py") and rel != f"{script}.py":
            names.add(rel[:-3])
            moving.append(name)
    return names, moving


def rewrite_imports(source: str, names: set[str], prefix: str, filename: str) -> str:
    """``source`` with every absolute import of a top-level name in ``names`` prefixed
    with ``prefix``; only the module names change, every line stays where it was."""
    try:
        tree = ast.parse(source, filename=filename)
    except SyntaxError as exc:
        raise IsolationError(f"{filename} does not parse: {exc}") from None
    lines = source.encode("utf-8").splitlines(keepends=True)
    edits: list[tuple[int, int, int, bytes]] = []  # (line, start, end, text), byte columns
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".", 1)[0] not in names:
                continue
            line = lines[node.lineno - 1]
            match = re.compile(rb"from\s+(" + re.escape(node.module.encode()) + rb")\b").match(
                line, node.col_offset)
            if match is None:
                raise IsolationError(f"{filename}:{node.lineno}: cannot locate the module name "
                                     f"of 'from {node.module} import ...' on its line.")
            edits.append((node.lineno, match.start(1), match.end(1),
                          f"{prefix}.{node.module}".encode()))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".", 1)[0] not in names:
                    continue
                if alias.asname is None and "." in alias.name:
                    raise IsolationError(
                        f"{filename}:{alias.lineno}: 'import {alias.name}' binds the name "
                        f"{alias.name.split('.')[0]!r} to a bundled package; write 'from "
                        f"{alias.name.rsplit('.', 1)[0]} import {alias.name.rsplit('.', 1)[1]}' "
                        f"or 'import {alias.name} as NAME' so the FMU can be isolated.")
                start = alias.col_offset
                text = f"{prefix}.{alias.name}" + ("" if alias.asname else f" as {alias.name}")
                edits.append((alias.lineno, start, start + len(alias.name.encode()),
                              text.encode()))
    for lineno, start, end, text in sorted(edits, reverse=True):
        line = lines[lineno - 1]
        lines[lineno - 1] = line[:start] + text + line[end:]
    return b"".join(lines).decode("utf-8")


def _package_init(prefix: str, model_identifier: str, digest: str) -> bytes:
    return (f'"""The bundled Python code of {model_identifier}.fmu under a name unique to its '
            f'content\n(cosim.build.isolation): SHA-256 {digest}."""\n\nBUILD_ID = {digest!r}\n'
            ).encode()


def guid_from_digest(digest: str) -> str:
    """The model description's GUID: the first 128 bits of the content digest."""
    return f"{digest[:8]}-{digest[8:12]}-{digest[12:16]}-{digest[16:20]}-{digest[20:32]}"


def isolate(fmu_path: str | Path) -> str:
    """Give the FMU's Python code names unique to its content (module docstring); return
    the prefix. The FMU must not be isolated already."""
    fmu_path = Path(fmu_path)
    entries = read_archive(fmu_path)
    script = entries[f"{_RESOURCES}slavemodule.txt"].decode().strip()
    if build_prefix(fmu_path) is not None:
        raise IsolationError(f"{fmu_path.name} is isolated already (slave module {script}).")
    digest = content_digest(entries)
    prefix = f"ftsc_{digest[:12]}"
    names, moving = _top_level_names(entries, script)
    root = ET.fromstring(entries["modelDescription.xml"])
    model_identifier = root.find("CoSimulation").get("modelIdentifier")

    out: dict[str, bytes] = {}
    for name, data in entries.items():
        if name in moving:
            name = f"{_RESOURCES}{prefix}/{name[len(_RESOURCES):]}"
        elif name == f"{_RESOURCES}{script}.py":
            name = f"{_RESOURCES}{prefix}_{script}.py"
        elif name == f"{_RESOURCES}slavemodule.txt":
            data = f"{prefix}_{script}".encode()
        elif name == "modelDescription.xml":
            root.set("guid", guid_from_digest(digest))
            data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
        if name.startswith(_RESOURCES) and name.endswith(".py"):
            data = rewrite_imports(data.decode("utf-8"), names, prefix, name).encode("utf-8")
        out[name] = data
    out[f"{_RESOURCES}{prefix}/__init__.py"] = _package_init(prefix, model_identifier, digest)
    write_archive(fmu_path, out)
    return prefix
