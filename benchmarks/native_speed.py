"""The native FMUs against the Python FMUs through the project's master, alternating in one
invocation (issue 21, item 9).

Default: a 10 s run (finite-time law, 64 rules, rough-lane, tau = 40 ms, h = 1 ms, every
controller output recorded, as ``cosim run`` does) in this process, ``--repeat`` rounds,
each round running, in turn (the order swapped every round), the Python plant and
controller, the native ones, and the native ones with the C loop turned off
(``native-py``: the master's Python loop, :mod:`cosim.engine.wired_python`). It prints per
run the whole run's wall time (loading the FMUs included) and the loop's (``WiredRows.run``
or ``PythonRows.run`` alone) in wall and in thread CPU time, per step and as a real-time
factor, then the best of the rounds and the ratios python / native. Wall time counts the
time this thread waits for a
core on a loaded machine; the CPU time does not.

``--long`` also drives ``benchmarks/long_drive_memory.py --flavours python,native`` (fresh
``cosim run`` processes, the one-hour ISO 8608 C drive and a 60 s one, peak memory of each);
``--tune`` runs ``cosim.tuning.search.tune`` with ``--trials`` trials (default 200, one Dask
worker) with each flavour in turn and prints both wall times and their ratio.

Run: ``python benchmarks/native_speed.py [--repeat 5] [--long] [--tune [--trials 200]]``.
A benchmark, not a test: nothing is asserted about the times.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim.build.fmus import build_all
from cosim.build.native import build_native_all
from cosim.engine import wired_master
from cosim.engine.point import RunPoint, run_point
from cosim.engine.wired_native import WiredRows
from cosim.engine.wired_python import PythonRows

HERE = Path(__file__).resolve().parent
POINT = RunPoint(road="rough-lane", controller="ft", delay=0.04, stop_time=10.0)
FLAVOURS = ("python", "native", "native-py")


class LoopClock:
    """Wall and thread CPU time spent in the master's loop, ``WiredRows.run`` or
    ``PythonRows.run`` (patched while measuring)."""

    def __init__(self):
        self.wall = self.cpu = 0.0
        self.originals = {cls: cls.run for cls in (WiredRows, PythonRows)}

    def __enter__(self):
        clock = self

        def timed(original):
            def run(rows, *args):
                w, c = time.perf_counter(), time.thread_time()
                try:
                    return original(rows, *args)
                finally:
                    clock.wall += time.perf_counter() - w
                    clock.cpu += time.thread_time() - c
            return run

        for cls, original in self.originals.items():
            cls.run = timed(original)
        return self

    def __exit__(self, *exc):
        for cls, original in self.originals.items():
            cls.run = original


def one_run(flavour: str, fmus: dict) -> dict:
    """Whole-run wall time and the loop's wall and CPU time of one run, in seconds."""
    kernel = wired_master.wired_kernel
    if flavour == "native-py":
        wired_master.wired_kernel = lambda: None
    try:
        with LoopClock() as clock:
            start = time.perf_counter()
            result = run_point(POINT, fmus)
            whole = time.perf_counter() - start
    finally:
        wired_master.wired_kernel = kernel
    if not result.success:
        raise SystemExit(f"the {flavour} run failed: {result.message}")
    return {"whole": whole, "loop": clock.wall, "loop_cpu": clock.cpu}


def _line(label: str, seconds: float, steps: int, simulated: float) -> str:
    return (f"{label} {seconds * 1e3:8.1f} ms = {seconds / steps * 1e6:6.2f} us/step "
            f"({simulated / seconds:6.1f}x real time)")


def ten_second_runs(fmus: dict[str, dict], repeat: int) -> None:
    steps, simulated = round(POINT.stop_time / POINT.step), POINT.stop_time
    print(f"10 s runs: ft, 64 rules, {POINT.road}, tau = {POINT.delay * 1e3:g} ms, "
          f"h = {POINT.step * 1e3:g} ms, {steps} steps, in this process; best of {repeat}")
    for flavour in FLAVOURS:  # a first run of each loads the libraries and builds the C loop
        one_run(flavour, fmus[flavour])
    times: dict[str, list[dict]] = {f: [] for f in FLAVOURS}
    for r in range(repeat):
        for flavour in (FLAVOURS if r % 2 == 0 else tuple(reversed(FLAVOURS))):
            t = one_run(flavour, fmus[flavour])
            times[flavour].append(t)
            print(f"  #{r + 1} {flavour:9s} " + _line("whole", t["whole"], steps, simulated)
                  + "; " + _line("loop", t["loop"], steps, simulated)
                  + f"; loop CPU {t['loop_cpu'] / steps * 1e6:6.2f} us/step", flush=True)
    best = {f: {k: min(t[k] for t in ts) for k in ts[0]} for f, ts in times.items()}
    for flavour, b in best.items():
        print(f"  best {flavour:9s} " + _line("whole", b["whole"], steps, simulated) + "; "
              + _line("loop", b["loop"], steps, simulated)
              + f"; loop CPU {b['loop_cpu'] / steps * 1e6:6.2f} us/step")
    for key in ("whole", "loop", "loop_cpu"):
        rounds = [p[key] / n[key] for p, n in zip(times["python"], times["native"])]
        ratio = best["python"][key] / best["native"][key]
        print(f"  python / native, {key:8s}: best {ratio:5.1f}x, per round median "
              f"{statistics.median(rounds):5.1f}x "
              f"({', '.join(f'{x:.1f}' for x in rounds)})")
    print(f"  native-py / native, loop CPU: "
          f"{best['native-py']['loop_cpu'] / best['native']['loop_cpu']:.2f}x (the C loop)")


def tuning(fmus: dict[str, dict], trials: int) -> None:
    import optuna  # noqa: PLC0415 - only for --tune

    from cosim.tuning.search import TuningSetup, tune  # noqa: PLC0415

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    setup = TuningSetup(trials=trials, batch=min(trials, 10), seed=0)
    walls = {}
    for flavour in ("python", "native"):
        start = time.perf_counter()
        result = tune(setup, {k: str(v) for k, v in fmus[flavour].items()}, workers=1)
        walls[flavour] = time.perf_counter() - start
        print(f"  tune, {flavour:6s}: {len(result.trials)} trials, {result.n_runs} runs, "
              f"{walls[flavour]:.1f} s wall ({result.n_runs / result.run_s:.2f} runs/s)",
              flush=True)
    print(f"  tune python / native: {walls['python'] / walls['native']:.2f}x")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="rounds of 10 s runs (default 5)")
    parser.add_argument("--long", action="store_true", help="also the one-hour drive")
    parser.add_argument("--tune", action="store_true", help="also cosim tune's search")
    parser.add_argument("--trials", type=int, default=200, help="trials of --tune (default 200)")
    args = parser.parse_args(argv)
    if args.repeat < 1 or args.trials < 1:
        parser.error(f"--repeat and --trials must be >= 1, got {args.repeat} and {args.trials}")
    with tempfile.TemporaryDirectory(prefix="native_speed_") as work:
        python = build_all(Path(work) / "python")
        native = {**python, **build_native_all(Path(work) / "native")}
        fmus = {"python": python, "native": native, "native-py": native}
        ten_second_runs(fmus, args.repeat)
        if args.tune:
            tuning(fmus, args.trials)
    if args.long:
        return subprocess.run([sys.executable, str(HERE / "long_drive_memory.py"),
                               "--flavours", "python,native"], check=False).returncode
    return 0


if __name__ == "__main__":
    sys.exit(main())
