"""Warm zig's global cache for the cross-build tests; .ci/run starts it in the background
while pip installs the project.

``zig cc`` builds the C runtime of a target (glibc 2.17 stubs, mingw-w64, compiler_rt) into
its global cache (``ZIG_GLOBAL_CACHE_DIR``, by default ``~/.cache/zig``) the first time the
target is used: minutes on a fresh machine for the targets of ``cosim build --fmus native
--platforms all``. This script compiles a small C file for each of them, with the zig of the
``ziglang`` package and the flags of ``cosim.build.native`` (read from its source: the
project is not installed yet), as a shared library like the FMUs', and the C host of
tests/native/test_platforms.py for its targets as that test does, so that the tests find
the cache warm.

Run: ``python .ci/warm_zig.py`` in the environment that has ``ziglang``. It prints each
compile's time; the exit status is 1 if one failed (the tests then meet the same failure).
"""

from __future__ import annotations

import ast
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: Exports one function, as an FMU does (zig 0.17's Mach-O linker crashed, signal 11, on a
#: dylib that exports nothing).
SOURCE = r"""
#include <math.h>
#include <stdio.h>
#if defined(_WIN32)
#define WARM_EXPORT __declspec(dllexport)
#else
#define WARM_EXPORT __attribute__((visibility("default")))
#endif
WARM_EXPORT double warm_value(double x);
WARM_EXPORT double warm_value(double x) { return exp(-0.3 * x) + sqrt(x); }
"""
#: The hosts' flags and the libraries they link (tests/native/test_platforms.py, ``_host``).
HOSTS = {"x86_64-windows-gnu": (), "aarch64-linux-gnu.2.17": ("-ldl",)}
#: The tests' C host itself, not a small program: built after a small one for Windows, it
#: still took zig 98 s on a fresh cache (parts of mingw-w64 that the small one does not
#: use), and the test paid that (198 s in CI) until it was warmed here.
HOST_SOURCE = REPO / "tests" / "support" / "c_host" / "c_host.c"


def constant(path: Path, name: str):
    """The literal value assigned to ``name`` at the top of the module ``path``."""
    for node in ast.parse(path.read_text()).body:
        target = node.target if isinstance(node, ast.AnnAssign) else (
            node.targets[0] if isinstance(node, ast.Assign) else None)
        if isinstance(target, ast.Name) and target.id == name:
            return ast.literal_eval(node.value)
    raise LookupError(f"{path} assigns no {name}")


def commands(zig: list[str], folder: Path) -> list[list[str]]:
    """The compiles that warm the cache: a shared library for each target of the FMI 2.0 and
    FMI 3.0 platform tables, an executable for each host target."""
    native = REPO / "cosim" / "build" / "native.py"
    cflags = constant(native, "CFLAGS")
    targets = {t for t, _ in constant(native, "FMI2_PLATFORMS").values()}
    targets |= {t for t, _ in constant(REPO / "cosim" / "build" / "native_fmi3.py",
                                       "FMI3_PLATFORMS").values()}
    source = folder / "warm.c"
    source.write_text(SOURCE)
    out = []
    for target in sorted(targets):
        flags = [f for f in cflags if not ("windows" in target and f == "-fPIC")]
        out.append([*zig, "-target", target, *flags, "-shared", "-o",
                    str(folder / f"lib_{target}.so"), str(source), "-lm"])
    for target, link in HOSTS.items():
        exe = ".exe" if "windows" in target else ""
        out.append([*zig, "-target", target, "-O2", "-Wall", "-Werror", "-o",
                    str(folder / f"c_host_{target}{exe}"), str(HOST_SOURCE), *link])
    return out


def main() -> int:
    zig = [sys.executable, "-m", "ziglang", "cc"]
    def run(cmd):
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        target = cmd[cmd.index("-target") + 1]
        kind = "host" if str(HOST_SOURCE) in cmd else "shared library"
        print(f"zig cc {target} ({kind}): {time.perf_counter() - start:.1f} s"
              + ("" if proc.returncode == 0 else
                 f", FAILED (exit status {proc.returncode}):\n{proc.stdout}{proc.stderr}"),
              flush=True)
        return proc.returncode != 0

    with tempfile.TemporaryDirectory(prefix="warm_zig_") as tmp:
        # Windows first, two at a time: its shared library and its host each take minutes
        # on a fresh cache, in parts of mingw-w64 of their own.
        cmds = sorted(commands(zig, Path(tmp)), key=lambda c: "windows" not in " ".join(c))
        with ThreadPoolExecutor(max_workers=2) as pool:
            failed = sum(pool.map(run, cmds))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
