"""Peak memory of a streamed run: 60 s against 3600 s of simulated time at 1 kHz.

Each drive runs in a fresh process (``cosim run``, which streams ``result.csv`` in chunks);
the benchmark prints each process's peak resident memory, the wall time, and checks that the
result file holds every row. ISO 8608 roads are evaluated on demand, a chunk at a time, so
neither the results nor the road grow with the drive.

Run: ``python benchmarks/long_drive_memory.py [--controller ft] [--road iso8608-C]``
(the hour takes several minutes).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def drive(seconds: float, controller: str, road: str, fmu_dir: str, out: Path) -> tuple:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--controller", controller,
                           "--road", road, "--stop-time", str(seconds), "--fmu-dir", fmu_dir,
                           "--out", str(out)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(proc.stderr)
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    with (out / "result.csv").open() as fh:
        rows = sum(1 for _ in fh) - 1
    return max(peak, before) / 1024, wall, rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="ft")
    parser.add_argument("--road", default="iso8608-C")
    parser.add_argument("--durations", default="60,3600", help="simulated seconds, comma separated")
    args = parser.parse_args(argv)
    from cosim.build.fmus import build_all

    work = Path(tempfile.mkdtemp(prefix="long_drive_"))
    fmu_dir = str(next(iter(build_all(work / "fmus").values())).parent)
    print(f"controller {args.controller}, road {args.road}, h = 1 ms")
    for seconds in (float(s) for s in args.durations.split(",")):
        # ru_maxrss of RUSAGE_CHILDREN is the largest child so far: run the short drive first.
        peak, wall, rows = drive(seconds, args.controller, args.road, fmu_dir,
                                 work / f"run_{seconds:g}")
        print(f"  {seconds:7.0f} s simulated: peak RSS {peak:7.1f} MB, {wall:7.1f} s wall, "
              f"{rows} rows (expected {round(seconds * 1000) + 1})")


if __name__ == "__main__":
    main()
