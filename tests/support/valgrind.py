"""valgrind memcheck for the drop-in tests: run a host process, report the memory errors
with a frame inside an FMU binary (``.../binaries/linux64/<id>.so``)."""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

#: Kinds of memcheck error that mean a touch of memory the process does not own.
MEMORY_ERRORS = ("InvalidRead", "InvalidWrite", "InvalidFree", "MismatchedFree",
                 "InvalidJump", "InvalidMemPool")
FMU_BINARY = "/binaries/linux64/"


@dataclass
class MemError:
    kind: str
    what: str
    frames: list[tuple[str, str]]  # (function, object file)

    def __str__(self) -> str:
        stack = "\n".join(f"    {fn} ({obj})" for fn, obj in self.frames[:12])
        return f"{self.kind}: {self.what}\n{stack}"


def require_valgrind() -> str:
    exe = shutil.which("valgrind")
    if exe is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind; .ci/run installs it): "
                    "the memcheck of a host process cannot run")
    return exe


def memcheck(cmd: list[str], xml_file: Path, env: dict | None = None, cwd=None,
             timeout: float = 600) -> tuple[subprocess.CompletedProcess, list[MemError]]:
    """Run ``cmd`` under memcheck; the errors with a frame in an FMU binary."""
    exe = require_valgrind()
    env = dict(os.environ if env is None else env)
    env["PYTHONMALLOC"] = "malloc"  # memcheck sees every Python allocation
    proc = subprocess.run([exe, "--tool=memcheck", "--leak-check=no", "--error-limit=no",
                           "--xml=yes", f"--xml-file={xml_file}", *cmd],
                          env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    errors = []
    root = ET.parse(xml_file).getroot()
    for error in root.iter("error"):
        kind = error.findtext("kind") or ""
        if kind not in MEMORY_ERRORS:
            continue
        frames = [(frame.findtext("fn") or "?", frame.findtext("obj") or "")
                  for stack in error.iter("stack") for frame in stack.iter("frame")]
        if any(FMU_BINARY in obj for _, obj in frames):
            errors.append(MemError(kind, error.findtext("what") or "", frames))
    return proc, errors
