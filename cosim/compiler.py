"""The C compiler the project builds with: the native FMUs (:mod:`cosim.build.native`) and
the master's C loop (:mod:`cosim.engine.native_loop`). A module of its own, so the engine
finds the compiler without importing the FMU build."""

from __future__ import annotations

import importlib.util
import shutil
import sys


def find_compiler() -> list[str] | None:
    """The C compiler command: the system ``cc``, else ``python -m ziglang cc`` when the
    PyPI package ``ziglang`` is installed, else None."""
    cc = shutil.which("cc")
    if cc is not None:
        return [cc]
    if importlib.util.find_spec("ziglang") is not None:
        return [sys.executable, "-m", "ziglang", "cc"]
    return None
