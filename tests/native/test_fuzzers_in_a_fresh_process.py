"""The call-sequence fuzzers (test_fmi_fuzzer.py, test_fmi3_fuzzer.py), run in a fresh
pytest process of their own.

Run in one process after tests/interop and the rest of tests/native, the fuzzers' checks that
the sequences reached the interesting outcomes (a restored intact state, a refused damaged
one) fail for three models (FMI 2.0 BaselineController, FMI 3.0 SuspensionController and
InputDelay), reproducibly, with the CI's own non-editable virtual environment (measured on
2026-12-21: ``COSIM_FUZZ_INNER=1 pytest tests/interop tests/native -k "not sanitizer and
not valgrind and not platforms and not fresh_process and not python_flavour"
--deselect tests/native/test_controller_core_b2b.py``, 33 min). In a process of their own
the same tests pass every time. What changes is the sequences, not the FMUs: in the failing
runs every status was still the one the standard allows (no status check failed), but the
calls were others (BaselineController: enterInitializationMode refused 274 times, out of
its phase, where the fresh process reaches exitInitializationMode OK 131 times). Hypothesis
derives the derandomized sequences from state of the process (for one, the pool of
constants it collects from the modules loaded so far); which earlier test changes them is
not found yet. Until it is, the fuzzers run here, where nothing else ran before them.
``COSIM_FUZZ_INNER=1`` is how the inner run collects them (tests/conftest.py).

The second test runs the native fuzzers once more against FMUs built with AddressSanitizer
and UndefinedBehaviorSanitizer (``$COSIM_TEST_NATIVE_FLAGS``, read by the FMU fixtures; the
sanitizer runtimes preloaded, leak detection off, as in test_controller_core_sanitizers.py):
a read or write out of bounds, a use after free or undefined behaviour in any sequence the
fuzzers make is a report on stderr, which fails the test even where the status was right.
The Python flavour's comparisons are left out of that run (they test statuses, which the
first run checks, and start CPython's pythonfmu FMUs under the sanitizer for nothing).
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from support.ctl_core import SANITIZE_FLAGS
from support.sanitizers import environment, reports, sanitizer_runtimes

from cosim.build.native import unpacked_binary_needs

pytestmark = pytest.mark.integration

HERE = Path(__file__).resolve().parent
FILES = ("test_fmi_fuzzer.py", "test_fmi3_fuzzer.py")


def _inner_run(tmp_path, env: dict, *options: str) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--basetemp",
         str(tmp_path / "inner"), *options, *(str(HERE / f) for f in FILES)],
        capture_output=True, text=True, env={**env, "COSIM_FUZZ_INNER": "1"},
        cwd=HERE.parents[1], timeout=1500, check=False)
    summary = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    assert " passed" in summary and "failed" not in summary and "skipped" not in summary, summary
    return proc


def test_the_fuzzers_pass_in_a_process_of_their_own(tmp_path):
    _inner_run(tmp_path, dict(os.environ))


@pytest.mark.slow
def test_the_native_fuzzers_pass_under_the_sanitizers(tmp_path):
    _, preload = sanitizer_runtimes()
    env = environment(preload, COSIM_TEST_NATIVE_FLAGS=" ".join(SANITIZE_FLAGS))
    proc = _inner_run(tmp_path, env, "-s", "-k", "not python_flavour")
    found = reports(proc.stdout + proc.stderr)
    assert not found, found[:20]
    # The FMUs the inner run fuzzed were the sanitized ones: each binary needs libasan.
    fuzzed = sorted((tmp_path / "inner").rglob("*.fmu"))
    assert len(fuzzed) >= 9, fuzzed  # five FMI 2.0 models, four or more FMI 3.0 ones
    for fmu in fuzzed:
        with zipfile.ZipFile(fmu) as zf:
            name = next(n for n in zf.namelist() if n.endswith(".so") and "linux" in n)
            binary = tmp_path / "binary.so"
            binary.write_bytes(zf.read(name))
        assert any("asan" in lib for lib in unpacked_binary_needs(binary)), (fmu, name)
