"""End-to-end speed of ``cosim run`` per output format, against the in-memory loop.

The figure is the one a user sees: the wall time of ``cosim run --stop-time 65`` minus that
of ``--stop-time 5`` (each a fresh process, prebuilt FMUs, no picture), which leaves 60 s
of simulated time without the start-up, the FMU loading and the summary. The in-memory
loop is the same difference for :func:`cosim.engine.master.run` in this process without
any result file (``keep_in_memory=False``, the scalar diagnostics, as ``cosim run``
records). Best of ``--repeat`` for each, the variants alternating so that the machine's
drift hits them alike.

Run: ``python benchmarks/end_to_end.py [--repeat 3] [--formats csv,mdf4,npz]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SHORT, LONG = 5.0, 65.0


def cosim_run(seconds: float, fmt: str, fmu_dir: str, out: Path) -> float:
    """Wall time [s] of one ``cosim run`` in a fresh process."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--stop-time", str(seconds),
                           "--format", fmt, "--no-plot", "-q", "--fmu-dir", fmu_dir,
                           "--out", str(out)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(proc.stderr)
    return wall


def in_memory(seconds: float, fmus: dict) -> float:
    """Wall time [s] of :func:`run` (no file) in this process."""
    from cosim.engine.controllers import SCALAR_DIAGNOSTICS
    from cosim.engine.point import RunPoint, run_point

    point = RunPoint(stop_time=seconds)
    t0 = time.perf_counter()
    result = run_point(point, fmus, keep_in_memory=False,
                       controller_outputs=SCALAR_DIAGNOSTICS)
    wall = time.perf_counter() - t0
    if not result.success:
        raise SystemExit(result.message)
    return wall


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--formats", default="csv,mdf4,npz")
    args = parser.parse_args(argv)
    from cosim.build import build_fmu
    from cosim.engine.point import POINT_FMUS

    work = Path(tempfile.mkdtemp(prefix="end_to_end_"))
    fmus = {name: build_fmu(name, work / "fmus") for name in POINT_FMUS}
    fmu_dir = str(work / "fmus")
    formats = args.formats.split(",")
    best = {name: {SHORT: float("inf"), LONG: float("inf")} for name in ["memory", *formats]}
    for _ in range(args.repeat):
        for seconds in (SHORT, LONG):
            best["memory"][seconds] = min(best["memory"][seconds], in_memory(seconds, fmus))
            for fmt in formats:
                wall = cosim_run(seconds, fmt, fmu_dir, work / f"{fmt}_{seconds:g}")
                best[fmt][seconds] = min(best[fmt][seconds], wall)
    simulated = LONG - SHORT
    loop = best["memory"][LONG] - best["memory"][SHORT]
    print(f"ft on the bump, tau = 40 ms, h = 1 ms; {LONG:g} s minus {SHORT:g} s of simulated "
          f"time, best of {args.repeat}")
    print(f"  {'variant':34s} {'wall [s]':>9s} {'x real time':>12s} {'vs in-memory':>13s}")
    print(f"  {'in-memory loop (no file)':34s} {loop:9.3f} {simulated / loop:12.1f} "
          f"{1.0:13.3f}")
    for fmt in formats:
        wall = best[fmt][LONG] - best[fmt][SHORT]
        print(f"  {'cosim run --format ' + fmt:34s} {wall:9.3f} {simulated / wall:12.1f} "
              f"{wall / loop:13.3f}")


if __name__ == "__main__":
    main()
