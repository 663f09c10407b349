"""The C controller core under AddressSanitizer and UndefinedBehaviorSanitizer.

How: the core is built with ``-fsanitize=address,undefined -fno-omit-frame-pointer
-fno-sanitize-recover=undefined`` into a shared library, and the back-to-back and the
refusal/state tests run once more in a fresh pytest process that loads it with ctypes
(``$CTL_CORE_LIB``). A sanitized library loaded into an unsanitized python needs the
sanitizer runtimes first in the process: ``LD_PRELOAD`` of the compiler's ``libasan.so``
and ``libubsan.so`` (``cc -print-file-name=...``). Leak detection is off in that process
(CPython keeps memory until exit on purpose); the inner pytest runs with ``-s`` so that a
report on stderr is not swallowed by its output capture. Leaks are checked instead in a process
without Python: the C benchmark driver, built with the same flags, creates, steps, saves,
loads and frees instances with LeakSanitizer on. A third test shows that the set-up does
see faults: a heap overflow and a signed overflow in a tiny library give reports.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from support import ctl_core
from support.paths import REPO
from support.sanitizers import environment, reports, sanitizer_runtimes

pytestmark = pytest.mark.slow
TESTS = ("tests/native/test_controller_core_b2b.py",
         "tests/native/test_controller_core_refusals_state.py")


@pytest.fixture(scope="module")
def sanitizer():
    """(compiler, LD_PRELOAD value) or a skip with the reason."""
    return sanitizer_runtimes()


def test_the_back_to_back_tests_pass_clean_against_the_sanitized_core(sanitizer, tmp_path):
    compiler, preload = sanitizer
    try:
        lib = ctl_core.build_core(tmp_path, ctl_core.SANITIZE_FLAGS, compiler, "libasan_ctl.so")
    except subprocess.CalledProcessError as exc:
        pytest.skip(f"{compiler} cannot build with the sanitizers: {exc.stderr[-500:]}")
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider", *TESTS],
        check=False, cwd=REPO, env=environment(preload, CTL_CORE_LIB=str(lib)),
        capture_output=True, text=True, timeout=1800)
    found = reports(run.stdout + run.stderr)
    assert run.returncode == 0 and not found, run.stdout[-3000:] + run.stderr[-3000:]
    assert " passed" in run.stdout


def test_the_c_driver_frees_everything_under_leak_sanitizer(sanitizer, tmp_path):
    compiler, _ = sanitizer
    driver = tmp_path / "step_bench"
    subprocess.run([compiler, *ctl_core.STRICT_FLAGS, *ctl_core.SANITIZE_FLAGS,
                    f"-I{ctl_core.NATIVE}", str(REPO / "benchmarks/native_controller_step.c"),
                    *sorted(str(p) for p in ctl_core.NATIVE.glob("*.c")), "-lm", "-o",
                    str(driver)], check=True, capture_output=True, text=True)
    run = subprocess.run([str(driver), "2000"], check=False, capture_output=True, text=True,
                         timeout=600,
                         env=environment("", leaks=True))
    assert run.returncode == 0 and not reports(run.stderr), run.stderr[-3000:]
    assert "us/step" in run.stdout


FAULTS = {
    "ERROR: AddressSanitizer: heap-buffer-overflow":
        "double fault(int i) { double *p = calloc((size_t)i, sizeof *p), v = p[i];\n"
        "    free(p); return v; }\n",
    "runtime error: signed integer overflow":
        "double fault(int i) { int big = 2147483647 - 1; return (double)(big + i); }\n",
}


@pytest.mark.parametrize("expected", list(FAULTS))
def test_the_set_up_reports_a_fault(sanitizer, tmp_path, expected):
    compiler, preload = sanitizer
    source = tmp_path / "faulty.c"
    source.write_text("#include <stdlib.h>\n" + FAULTS[expected])
    lib = tmp_path / "libfaulty.so"
    subprocess.run([compiler, *ctl_core.SANITIZE_FLAGS, "-O1", "-fPIC", "-shared", str(source),
                    "-o", str(lib)], check=True, capture_output=True, text=True)
    script = (f"import ctypes; f = ctypes.CDLL({str(lib)!r}).fault; "
              "f.restype = ctypes.c_double; f.argtypes = [ctypes.c_int]; f(2)")
    run = subprocess.run([sys.executable, "-c", script], check=False, capture_output=True,
                         text=True, env=environment(preload), timeout=120)
    assert run.returncode != 0
    assert expected in run.stderr, run.stderr[-2000:]
