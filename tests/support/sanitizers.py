"""Running native code under AddressSanitizer and UndefinedBehaviorSanitizer from a Python
process: the runtimes to preload, the environment, and the reports to look for
(tests/native/test_controller_core_sanitizers.py says why each is so)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from support import ctl_core

REPORTS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:")


def sanitizer_runtimes() -> tuple[str, str]:
    """(compiler, the LD_PRELOAD value of its libasan and libubsan), or a skip with the
    reason."""
    compiler = ctl_core.find_compiler()
    if compiler is None:
        pytest.skip("no C compiler (cc, gcc, clang or $CC) to build with the sanitizers")
    runtimes = []
    for name in ("libasan.so", "libubsan.so"):
        found = subprocess.run([compiler, f"-print-file-name={name}"], check=False,
                               capture_output=True, text=True).stdout.strip()
        if not Path(found).is_file():
            pytest.skip(f"{compiler} does not know where its {name} is (-print-file-name)")
        runtimes.append(found)
    return compiler, " ".join(runtimes)


def environment(preload: str, leaks: bool = False, **extra) -> dict:
    """This process's environment with the sanitizers' options, ``extra`` and the
    runtimes preloaded (none if ``preload`` is empty)."""
    env = dict(os.environ, **extra)
    env["ASAN_OPTIONS"] = f"detect_leaks={int(leaks)}"
    env["UBSAN_OPTIONS"] = "print_stacktrace=1"
    if preload:
        env["LD_PRELOAD"] = preload
    return env


def reports(text: str) -> list[str]:
    """The lines of ``text`` that are a sanitizer's report."""
    return [line for line in text.splitlines() if any(r in line for r in REPORTS)]
