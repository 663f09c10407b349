"""Time the C controller core's step: compile benchmarks/native_controller_step.c with the
core (fmu_controller/native) and run it.

The driver times ``ctl_step`` with the paper's 64 rules at h = 1 ms in thread CPU time, best
of five runs, with the PE check lambda_min(H) every 0.1 s (the default), without it, and
one lambda_min(H) alone; no FMI and no Python in the timed process. It is a benchmark, not
a timed test: the figures depend on the machine and on what else runs on it.

Run: ``python benchmarks/native_controller_step.py [--steps 200000] [--cc cc]
[--flags "-O2"]`` (the default flags are the core's strict ones,
``-std=c99 -Wall -Wextra -Werror -pedantic -O2``).
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
NATIVE = REPO / "fmu_controller" / "native"
DRIVER = REPO / "benchmarks" / "native_controller_step.c"
STRICT_FLAGS = "-std=c99 -Wall -Wextra -Werror -pedantic -O2"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200000, help="steps per timed run")
    parser.add_argument("--cc", default=shutil.which("cc") or "gcc", help="C compiler")
    parser.add_argument("--flags", default=STRICT_FLAGS, help="compiler flags")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be >= 1, got {args.steps}.")
    with tempfile.TemporaryDirectory() as folder:
        program = Path(folder) / "native_controller_step"
        command = [args.cc, *shlex.split(args.flags), f"-I{NATIVE}", str(DRIVER),
                   *sorted(str(p) for p in NATIVE.glob("*.c")), "-lm", "-o", str(program)]
        built = subprocess.run(command, capture_output=True, text=True, check=False)
        if built.returncode != 0:
            print(f"Compiling failed: {shlex.join(command)}\n{built.stderr}", file=sys.stderr)
            return 1
        print(f"built with: {args.cc} {args.flags}")
        return subprocess.run([str(program), str(args.steps)], check=False).returncode


if __name__ == "__main__":
    sys.exit(main())
