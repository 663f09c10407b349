"""The full vehicle with four native controllers through the project's master, beside the
quarter car through the same master (issue 23, item 9), alternating in one invocation.

Each round runs, in turn (the order reversed every other round):

* ``vehicle``: :func:`cosim.engine.vehicle_run.run_vehicle` with the native
  ``VehicleRidePlant`` and four native ``SuspensionController`` instances (ft, 64 rules,
  tau = 20 ms, ``--delay``), 10 s on ISO 8608 class C at 20 m/s, h = 1 ms, the scalar
  diagnostics of each corner recorded (run_vehicle's default);
* ``quarter``: the quarter car, N = 1 of the same master
  (:func:`cosim.engine.wired_master.run_wired` over
  :func:`cosim.engine.wiring.quarter_car_table`), the same native controller, delay, road
  class, speed, step and recorded diagnostics;
* with ``--python-loop`` also both with the master's C loop switched off (``-py``: the
  Python loop of ``run_wired``, :mod:`cosim.engine.wired_native`).

It prints per run the whole run's wall time (loading the FMUs and making the road
included) and the loop's (``wired_master._loop``) in wall and thread CPU time, per step and
as a real-time factor, then the best of the rounds and the vehicle's cost per step over
the quarter car's. Wall time counts the time this thread waits for a core on a loaded
machine; the CPU time does not.

Why 20 ms: at the project's default 40 ms the four ft controllers make this run diverge
in roll at t = 4.37 s (the body rolls 0.8 rad; 30 ms still completes), and a run that
stops early times nothing. What a step costs does not depend on the delay.

``--reference REV``: also ``vehicle-ref``, the vehicle with the native FMUs built from git
revision REV (a fresh Python whose ``cosim`` is that revision's builds them), through this
tree's master and C loop, alternating with the others: the ratio of the FMUs' cost in one
invocation.

Run: ``python benchmarks/vehicle_speed.py [--repeat 5] [--delay 0.02] [--python-loop]
[--reference REV]``.
A benchmark, not a test: nothing is asserted about the times.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim.build.native import build_native_all
from cosim.build.vehicle import build_vehicle_fmu
from cosim.engine import wired_master, wired_native
from cosim.engine.controllers import make_controller, scalar_diagnostics
from cosim.engine.experiment import Experiment
from cosim.engine.vehicle_run import run_vehicle
from cosim.engine.wiring import quarter_car_table
from cosim.roads import make_road

ROAD, SPEED, STOP_TIME, STEP, LAW = "iso8608-C", 20.0, 10.0, 1e-3, "ft"
DELAY = 0.02
STEPS = round(STOP_TIME / STEP)


class LoopClock:
    """Wall and thread CPU time spent in ``wired_master._loop`` (patched while measuring)."""

    def __init__(self):
        self.wall = self.cpu = 0.0
        self.original = wired_master._loop

    def __enter__(self):
        clock, original = self, self.original

        def timed(*args):
            w, c = time.perf_counter(), time.thread_time()
            try:
                return original(*args)
            finally:
                clock.wall += time.perf_counter() - w
                clock.cpu += time.thread_time() - c

        wired_master._loop = timed
        return self

    def __exit__(self, *exc):
        wired_master._loop = self.original


def vehicle(fmus: dict, delay: float):
    return run_vehicle(fmus, ROAD, controller=LAW, delay=delay, speed=SPEED,
                       stop_time=STOP_TIME, step=STEP)


def quarter(fmus: dict, delay: float):
    experiment = Experiment(road=make_road(ROAD, SPEED, duration=STOP_TIME),
                            stop_time=STOP_TIME, step=STEP, delay=delay)
    table = quarter_car_table(fmus["QuarterCarPlant"], experiment.road, delay,
                              make_controller(LAW, fmus, delay),
                              diagnostics=scalar_diagnostics(LAW))
    return wired_master.run_wired(table, experiment)


CASES = {"vehicle": vehicle, "quarter": quarter, "vehicle-py": vehicle, "quarter-py": quarter,
         "vehicle-ref": vehicle}
REPO = Path(__file__).resolve().parents[1]


def reference_fmus(revision: str, work: Path) -> dict:
    """The native FMUs of the vehicle run built from git ``revision`` of this repository."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", revision],
                             capture_output=True, check=False)
    if archive.returncode != 0:
        raise SystemExit(f"git archive {revision} failed: {archive.stderr.decode()}")
    tree = work / "reference"
    tree.mkdir(parents=True)
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    code = ("import json, sys; from pathlib import Path; "
            "from cosim.build.native import build_native_all; "
            "from cosim.build.vehicle import build_vehicle_fmu; d = Path(sys.argv[1]); "
            "f = {**build_native_all(d / 'native'), "
            "'VehicleRidePlant': build_vehicle_fmu(d / 'vehicle', 'native')}; "
            "print(json.dumps({k: str(v) for k, v in f.items()}))")
    done = subprocess.run([sys.executable, "-c", code, str(work / "reference-fmus")], cwd=tree,
                          env={**os.environ, "PYTHONPATH": str(tree)}, capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"Building the FMUs of {revision} failed:\n{done.stderr}")
    return {k: Path(v) for k, v in json.loads(done.stdout.strip().splitlines()[-1]).items()}


def one_run(case: str, fmus: dict, delay: float) -> dict:
    """Whole-run wall time and the loop's wall and CPU time of one run, in seconds."""
    kernel = wired_master.wired_kernel
    if case.endswith("-py"):
        wired_master.wired_kernel = lambda: None
    engaged = []
    run = wired_native.WiredRows.run

    def spy(self, *args):
        engaged.append(True)
        return run(self, *args)

    wired_native.WiredRows.run = spy
    try:
        with LoopClock() as clock:
            start = time.perf_counter()
            result = CASES[case](fmus, delay)
            whole = time.perf_counter() - start
    finally:
        wired_master.wired_kernel, wired_native.WiredRows.run = kernel, run
    if not result.success or len(result.time) != STEPS + 1:
        raise SystemExit(f"the {case} run failed: {result.message}")
    if bool(engaged) == case.endswith("-py"):
        raise SystemExit(f"the {case} run did not run the loop it names (C loop: "
                         f"{bool(engaged)})")
    return {"whole": whole, "loop": clock.wall, "loop_cpu": clock.cpu}


def _line(label: str, seconds: float) -> str:
    return (f"{label} {seconds * 1e3:8.1f} ms = {seconds / STEPS * 1e6:6.2f} us/step "
            f"({STOP_TIME / seconds:6.1f}x real time)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="rounds (default 5)")
    parser.add_argument("--delay", type=float, default=DELAY,
                        help=f"tau of every controller [s] (default {DELAY:g})")
    parser.add_argument("--python-loop", action="store_true",
                        help="also both with the master's C loop switched off")
    parser.add_argument("--reference", metavar="REV",
                        help="also the vehicle with the native FMUs of git revision REV")
    args = parser.parse_args(argv)
    if args.repeat < 1 or not args.delay >= 0:
        parser.error(f"--repeat must be >= 1 and --delay >= 0, got {args.repeat} and "
                     f"{args.delay}")
    if wired_native.wired_kernel() is None:
        raise SystemExit("the master's C loop cannot be built here (no C compiler, or "
                         "COSIM_NATIVE_LOOP=0)")
    cases = tuple(c for c in CASES if c != "vehicle-ref") if args.python_loop \
        else ("vehicle", "quarter")
    cases += ("vehicle-ref",) if args.reference else ()
    with tempfile.TemporaryDirectory(prefix="vehicle_speed_") as work:
        fmus = {**build_native_all(Path(work) / "native"),
                "VehicleRidePlant": build_vehicle_fmu(Path(work) / "vehicle", "native")}
        of = {c: fmus for c in cases}
        if args.reference:
            of["vehicle-ref"] = reference_fmus(args.reference, Path(work))
        print(f"10 s runs: {LAW}, 64 rules, tau = {args.delay * 1e3:g} ms, {ROAD} at "
              f"{SPEED:g} m/s, "
              f"h = {STEP * 1e3:g} ms, {STEPS} steps, native FMUs, run_wired; "
              f"best of {args.repeat}")
        for case in cases:  # a first run of each loads the libraries
            one_run(case, of[case], args.delay)
        times: dict[str, list[dict]] = {c: [] for c in cases}
        for r in range(args.repeat):
            for case in (cases if r % 2 == 0 else tuple(reversed(cases))):
                t = one_run(case, of[case], args.delay)
                times[case].append(t)
                print(f"  #{r + 1} {case:10s} " + _line("whole", t["whole"]) + "; "
                      + _line("loop", t["loop"])
                      + f"; loop CPU {t['loop_cpu'] / STEPS * 1e6:6.2f} us/step", flush=True)
    best = {c: {k: min(t[k] for t in ts) for k in ts[0]} for c, ts in times.items()}
    for case, b in best.items():
        print(f"  best {case:10s} " + _line("whole", b["whole"]) + "; " + _line("loop", b["loop"])
              + f"; loop CPU {b['loop_cpu'] / STEPS * 1e6:6.2f} us/step")
    for key in ("loop", "loop_cpu"):
        print(f"  vehicle / quarter car per step, {key:8s}: "
              f"{best['vehicle'][key] / best['quarter'][key]:.2f}x")
    if args.reference:
        median = {c: {k: statistics.median(t[k] for t in times[c]) for k in ("whole", "loop_cpu")}
                  for c in ("vehicle", "vehicle-ref")}
        for key in ("whole", "loop_cpu"):
            print(f"  vehicle with {args.reference}'s FMUs / with this tree's, {key:8s}: "
                  f"best {best['vehicle-ref'][key] / best['vehicle'][key]:.2f}x, median "
                  f"{median['vehicle-ref'][key] / median['vehicle'][key]:.2f}x")
    if args.python_loop:
        for name in ("vehicle", "quarter"):
            print(f"  {name} Python loop / C loop, loop CPU: "
                  f"{best[name + '-py']['loop_cpu'] / best[name]['loop_cpu']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
