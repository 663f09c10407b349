"""Test-only FMUs, built from the slaves in ``support/fault_fmus`` like the project's own."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

from cosim.build import FmuSource, build_script
from support.paths import SUPPORT

FAULT_FMUS = SUPPORT / "fault_fmus"


def build_test_fmu(module_name: str, class_name: str, packages: tuple[str, ...], out_dir,
                   embed_paths: bool = True) -> Path:
    """Build the slave ``class_name`` of ``support/fault_fmus/<module_name>.py``."""
    path = FAULT_FMUS / f"{module_name}.py"
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    source = FmuSource(class_name, module_name, packages)
    return build_script(path, getattr(module, class_name), source, out_dir,
                        embed_paths=embed_paths)


def native_test_flags() -> tuple[str, ...]:
    """Compiler flags added to every native FMU the tests build: ``$COSIM_TEST_NATIVE_FLAGS``
    (space-separated), set only by the sanitized fuzzer run of
    tests/native/test_fuzzers_in_a_fresh_process.py; empty otherwise."""
    return tuple(os.environ.get("COSIM_TEST_NATIVE_FLAGS", "").split())
