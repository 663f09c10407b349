"""Peak memory and wall time of streamed long drives: 60 s against 3600 s of simulated time
at 1 kHz, optionally against the code of another revision, alternating.

Each drive runs in a fresh process (``cosim run`` with its defaults: ``result.csv``, streamed
in chunks, and ``run.png``); the benchmark prints each process's own peak resident memory
(``os.wait4``), its wall time, and checks that the result file holds every row. ISO 8608
roads are evaluated on demand, a chunk at a time, so neither the results nor the road grow
with the drive.

With ``--reference REV`` the same drives also run on the code of revision ``REV`` of this
repository (``git archive``, its FMUs built by its own ``cosim build``), alternating with the
current code and swapping the order every round (reference first, then current first), and
the benchmark prints the ratio of each pair and their median. A speed-up is judged by those
ratios: this machine's speed drifts by a factor of two within minutes, so wall times of
different days, or even of different quarters of an hour, do not compare.

With ``--flavours python,native`` the current code drives once with the Python FMUs and
once with the native plant and controller (``cosim build --fmus native``'s, put in a folder
of their own beside the other Python FMUs, so ``cosim run --fmu-dir`` loads them), alternating
in the same way, and the benchmark prints the ratio python / native of each round.

Run: ``python benchmarks/long_drive_memory.py [--controller ft] [--road iso8608-C]
[--durations 60,3600] [--reference cb9ea14 --rounds 2] [--flavours python,native]`` (the
hour takes several minutes a drive).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def drive(seconds: float, controller: str, road: str, fmu_dir: Path, out: Path,
          pythonpath: Path) -> tuple[float, float, int]:
    """``(peak RSS [MB], wall [s], rows of result.csv)`` of one ``cosim run`` in a fresh
    process that imports the project from ``pythonpath``."""
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    out.mkdir(parents=True, exist_ok=True)
    with (out / "stdout.txt").open("wb") as so, (out / "stderr.txt").open("wb") as se:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", "--controller",
                                 controller, "--road", road, "--stop-time", str(seconds),
                                 "--fmu-dir", str(fmu_dir), "--out", str(out)],
                                stdout=so, stderr=se, env=env, cwd=out)
        _, status, usage = os.wait4(proc.pid, 0)  # this child's own rusage
        wall = time.perf_counter() - t0
    code = proc.returncode = os.waitstatus_to_exitcode(status)  # reaped: Popen must not wait
    if code != 0:
        raise SystemExit(f"cosim run (the code in {pythonpath}) exited with "
                         f"{code}:\n{(out / 'stderr.txt').read_text()}")
    with (out / "result.csv").open() as fh:
        rows = sum(1 for _ in fh) - 1
    shutil.rmtree(out)  # the hour's result.csv is about 0.7 GB
    return usage.ru_maxrss / 1024, wall, rows


def checkout(revision: str, work: Path) -> tuple[Path, Path]:
    """The code of ``revision`` in ``work/reference`` and its FMUs in ``work/reference_fmus``."""
    code, fmus = work / "reference", work / "reference_fmus"
    code.mkdir(parents=True)
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision],
                                 capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        detail = getattr(exc, "stderr", b"") or str(exc).encode()
        raise SystemExit(f"--reference {revision}: git archive failed: "
                         f"{detail.decode(errors='replace').strip()}") from None
    subprocess.run(["tar", "-x", "-C", str(code)], input=archive, check=True)
    env = {**os.environ, "PYTHONPATH": str(code)}
    built = subprocess.run([sys.executable, "-m", "cosim", "build", "--out", str(fmus)],
                           capture_output=True, text=True, env=env, cwd=code)
    if built.returncode != 0:
        raise SystemExit(f"--reference {revision}: cosim build failed:\n{built.stderr}")
    return code, fmus


#: The flavours --flavours accepts.
FLAVOURS = ("python", "native")


def flavour_dirs(flavours: list[str], work: Path) -> dict[str, Path]:
    """``{flavour: FMU folder}``: the Python FMUs in ``work/fmus``; for ``native`` a folder
    of the same FMUs with the native plant and controller in place of theirs."""
    from cosim.build.fmus import build_all
    from cosim.build.native import build_native_all

    python = build_all(work / "fmus")
    dirs = {"python": next(iter(python.values())).parent}
    if "native" in flavours:
        mixed = work / "native_fmus"
        mixed.mkdir()
        for path in python.values():
            shutil.copy2(path, mixed / path.name)
        for path in build_native_all(work / "native_build").values():
            shutil.copy2(path, mixed / path.name)  # the same file names: they replace
        dirs["native"] = mixed
    return {f: dirs[f] for f in flavours}


def drives(args, durations: list[float], work: Path) -> None:
    """Build, check out, drive and print (see the module docstring)."""
    import cosim

    # The drives import the project from where this process did (the checkout or the install).
    current = Path(cosim.__file__).resolve().parents[1]
    flavours = args.flavours or ["python"]
    dirs = flavour_dirs(flavours, work)
    codes = ({f: (current, d) for f, d in dirs.items()} if args.flavours
             else {"current": (current, dirs["python"])})
    if args.reference:
        codes["reference"] = checkout(args.reference, work)
    print(f"controller {args.controller}, road {args.road}, h = 1 ms"
          + (f"; reference: revision {args.reference}" if args.reference else ""))
    for seconds in durations:
        walls: dict[str, list[float]] = {name: [] for name in codes}
        for i in range(args.rounds):
            order = list(codes) if i % 2 == 0 else list(reversed(codes))
            for name in order:
                pythonpath, fmu_dir = codes[name]
                peak, wall, rows = drive(seconds, args.controller, args.road, fmu_dir,
                                         work / f"{name}_{seconds:g}_{i}", pythonpath)
                walls[name].append(wall)
                print(f"  {name:9s} {seconds:7.0f} s simulated: peak RSS {peak:7.1f} MB, "
                      f"{wall:7.1f} s wall, {rows} rows (expected {round(seconds * 1000) + 1})",
                      flush=True)
        if args.reference:
            ratios = [r / c for r, c in zip(walls["reference"], walls["current"])]
            listed = ", ".join(f"{r:.3f}" for r in ratios)
            print(f"  {seconds:g} s: reference / current wall per round {listed}; median "
                  f"{statistics.median(ratios):.3f}", flush=True)
        if args.flavours and len(flavours) == 2:
            ratios = [p / n for p, n in zip(walls["python"], walls["native"])]
            listed = ", ".join(f"{r:.3f}" for r in ratios)
            print(f"  {seconds:g} s: python / native wall per round {listed}; median "
                  f"{statistics.median(ratios):.3f}", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="ft")
    parser.add_argument("--road", default="iso8608-C")
    parser.add_argument("--durations", default="60,3600", help="simulated seconds, comma separated")
    parser.add_argument("--reference", metavar="REV",
                        help="also drive the code of this git revision, alternating")
    parser.add_argument("--rounds", type=int, default=1,
                        help="drives of each duration per code (default 1)")
    parser.add_argument("--flavours", type=lambda text: text.split(","), default=None,
                        help="drive the current code with these FMU flavours, alternating "
                             "(python, native or python,native)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    if args.flavours is not None:
        unknown = [f for f in args.flavours if f not in FLAVOURS]
        if unknown or not args.flavours or len(set(args.flavours)) != len(args.flavours):
            parser.error(f"--flavours takes python, native or both, comma separated, each "
                         f"once; got {','.join(args.flavours)!r}")
    durations = [float(s) for s in args.durations.split(",")]
    work = Path(tempfile.mkdtemp(prefix="long_drive_"))
    try:
        drives(args, durations, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
