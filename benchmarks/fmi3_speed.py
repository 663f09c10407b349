"""The master with the FMI 3.0 variants of the native FMUs against their FMI 2.0 FMUs, in the
C loop and in the Python loop, alternating in one invocation (issue 22, item 3).

A 10 s run (finite-time law, 64 rules, rough-lane, tau = 40 ms, h = 1 ms, every controller
output recorded, as ``cosim run --record-weights`` does), ``--repeat`` rounds, each running
in turn (the order reversed every other round) FMI 2.0 and FMI 3.0 with the C loop
(:mod:`cosim.engine.wired_native`) and with it turned off (the master's Python loop,
:mod:`cosim.engine.wired_python`, where FMI 3.0 costs one Python call more per FMI call).
It prints the loop's thread CPU time (``WiredRows.run`` or ``PythonRows.run`` alone) per
step, the best of the rounds and the ratios FMI 3 / FMI 2, and whether the results of the
two versions are the same bits.

Run: ``python benchmarks/fmi3_speed.py [--repeat 5]``. A benchmark: nothing is asserted
about the times.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.build.native import build_native_all
from cosim.build.native_fmi3 import build_native3_all
from cosim.engine import wired_master
from cosim.engine.point import RunPoint, run_point
from cosim.engine.wired_native import WiredRows
from cosim.engine.wired_python import PythonRows

POINT = RunPoint(road="rough-lane", controller="ft", delay=0.04, stop_time=10.0)
CASES = (("2", "C"), ("3", "C"), ("2", "Python"), ("3", "Python"))
#: The master's two loops (the rows of a run, its initialisation excluded).
LOOPS = (WiredRows, PythonRows)


def one_run(fmus: dict, loop: str):
    """The loop's thread CPU time [s] of one run, and the result."""
    kernel, spent = wired_master.wired_kernel, [0.0]
    originals = {cls: cls.run for cls in LOOPS}

    def timed(original):
        def run(self, *args):
            start = time.thread_time()
            try:
                return original(self, *args)
            finally:
                spent[0] += time.thread_time() - start
        return run

    if loop == "Python":
        wired_master.wired_kernel = lambda: None
    for cls, original in originals.items():
        cls.run = timed(original)
    try:
        result = run_point(POINT, fmus)
    finally:
        wired_master.wired_kernel = kernel
        for cls, original in originals.items():
            cls.run = original
    if not result.success:
        raise SystemExit(f"the run failed: {result.message}")
    return spent[0], result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="rounds (default 5)")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat must be >= 1, got {args.repeat}")
    steps = round(POINT.stop_time / POINT.step)
    with tempfile.TemporaryDirectory(prefix="fmi3_speed_") as work:
        fmus = {"2": build_native_all(Path(work) / "native"),
                "3": build_native3_all(Path(work) / "native-fmi3")}
        print(f"10 s runs: ft, 64 rules, {POINT.road}, tau = {POINT.delay * 1e3:g} ms, "
              f"h = {POINT.step * 1e3:g} ms, {steps} steps, every controller output; loop "
              f"CPU time per step, best of {args.repeat}")
        results = {case: one_run(fmus[case[0]], case[1])[1] for case in CASES}  # warm up
        same = all(np.array_equal(results[("2", loop)].signals[n],
                                  results[("3", loop)].signals[n], equal_nan=True)
                   for loop in ("C", "Python") for n in results[("2", loop)].signals)
        times: dict = {case: [] for case in CASES}
        for r in range(args.repeat):
            for case in (CASES if r % 2 == 0 else tuple(reversed(CASES))):
                times[case].append(one_run(fmus[case[0]], case[1])[0])
        best = {case: min(t) / steps * 1e6 for case, t in times.items()}
        for (fmi, loop), us in best.items():
            print(f"  FMI {fmi}, {loop:6s} loop: {us:6.2f} us/step "
                  f"({', '.join(f'{t / steps * 1e6:.2f}' for t in times[(fmi, loop)])})")
        for loop in ("C", "Python"):
            print(f"  FMI 3 / FMI 2, {loop:6s} loop: {best[('3', loop)] / best[('2', loop)]:.2f}x")
        print(f"  results of FMI 3 and FMI 2 the same bits: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
