"""The FMI call-sequence fuzzer's long run (issue 22, item 5; checklist item 38).

Builds native FMUs from source into a temporary folder (the plant and the controller, or
``--models``: any of the native models) and runs a state machine on each, in this process
(a crash ends the run), up to ``--sequences`` random call sequences of up to ``--calls``
calls per FMU:

* ``--fmi 2``: the FMI 2.0 FMUs, machine ``tests/support/fmi_fuzzer.py``; with
  ``--python`` the pythonfmu FMUs are driven beside them with the same calls and their
  statuses compared (slow: a Python instance takes milliseconds to make);
* ``--fmi 3``: the FMI 3.0 variants, machine ``tests/support/fmi3_fuzzer.py``, with the
  native FMI 2.0 FMU of the same model driven beside each (the corresponding calls must
  give the same statuses and values; ``--no-twin`` leaves it out).

``--minutes`` bounds the run: the sequences go in rounds of ``--round`` (hypothesis runs
each round with new random sequences), and no round starts after the time is up (the FMUs
share it equally). It prints, per FMU, the number of sequences and calls run, the time, the
rate, every (call, status) outcome counted, and the first failing sequence (shrunk) if one
was found; the exit status is 1 when a sequence failed.

Run: ``nice python benchmarks/fmi_fuzz.py --fmi 2 --sequences 50000 --minutes 60`` (and the
same with ``--fmi 3``). Hypothesis counts its examples its own way: the sequences started
(printed) exceed those asked for by a few per cent. The figures measured are in
docs/native-fmus.md ("The call-sequence fuzzer").
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis.stateful import run_state_machine_as_test

# The FMU packages before tests/ joins the path: it holds test folders of the same names.
import fmu_baseline  # noqa: F401
import fmu_common  # noqa: F401
import fmu_controller  # noqa: F401
import fmu_delay  # noqa: F401
import fmu_plant  # noqa: F401
import fmu_road  # noqa: F401
from cosim.build.native import NATIVE_MODELS, build_native_fmu
from cosim.build.native_fmi3 import build_native3_fmu

sys.path.append(str(Path(__file__).resolve().parent.parent / "tests"))
from support.fmi3_fuzzer import make_machine3  # noqa: E402
from support.fmi_fuzzer import make_machine  # noqa: E402

#: The FMUs fuzzed by default (``--models`` picks others).
MODELS = ("QuarterCarPlant", "SuspensionController")
#: Outcomes that are bookkeeping, not FMI calls.
_NOT_CALLS = ("sequence", "compared", "compared with FMI 2.0", "python retired",
              "FMI 2.0 twin retired", "after an Error")


def fuzz(name: str, machine, sequences: int, calls: int, seconds: float,
         rounds: int) -> tuple[bool, int]:
    """Run one FMU's machine in rounds until ``sequences`` or ``seconds``; print what it
    found; (no sequence failed, sequences run)."""
    start = time.perf_counter()
    failure, asked = None, 0
    while asked < sequences and time.perf_counter() - start < seconds:
        n = min(rounds, sequences - asked)
        config = settings(max_examples=n, stateful_step_count=calls, deadline=None,
                          database=None, suppress_health_check=list(HealthCheck))
        asked += n
        try:
            run_state_machine_as_test(machine, settings=config)
        except Exception as exc:  # the failing sequence, shrunk: reported, not raised
            failure = exc
            break
    elapsed = time.perf_counter() - start
    found = machine.found
    runs = found[("sequence", "started")]
    total = sum(n for (f, _), n in found.items() if f not in _NOT_CALLS)
    print(f"{name}: {runs} sequences, {total} calls in {elapsed:.1f} s "
          f"({runs / elapsed:.1f} sequences/s, {total / elapsed:.0f} calls/s)")
    for (what, outcome), n in sorted(found.items()):
        if what != "sequence":
            print(f"  {what:36s} {outcome:12s} {n}")
    print(f"  {name}: no failing sequence" if failure is None else
          f"  {name}: FAILED\n{failure}", flush=True)
    return failure is None, runs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                        help="the FMI version of the FMUs fuzzed (default 2)")
    parser.add_argument("--sequences", type=int, default=2000,
                        help="random call sequences per FMU at most (default 2000)")
    parser.add_argument("--calls", type=int, default=40, help="most calls in one sequence")
    parser.add_argument("--minutes", type=float, default=None,
                        help="stop starting new rounds after this long (all FMUs together)")
    parser.add_argument("--round", type=int, default=500,
                        help="sequences per hypothesis run (default 500)")
    parser.add_argument("--python", action="store_true",
                        help="--fmi 2: drive the Python flavour too and compare statuses")
    parser.add_argument("--no-twin", action="store_true",
                        help="--fmi 3: do not drive the FMI 2.0 FMU beside the FMI 3.0 one")
    parser.add_argument("--models", default=",".join(MODELS),
                        help=f"comma-separated native models to fuzz, of {', '.join(NATIVE_MODELS)}"
                             f" (default {','.join(MODELS)})")
    args = parser.parse_args(argv)
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    unknown = [m for m in models if m not in NATIVE_MODELS]
    if unknown or not models:
        parser.error(f"--models {args.models!r}: {', '.join(unknown) or 'empty'} is not a "
                     f"native model; use some of {', '.join(NATIVE_MODELS)}")
    if args.sequences < 1 or args.calls < 1 or args.round < 1:
        parser.error(f"--sequences, --calls and --round must be >= 1, got {args.sequences}, "
                     f"{args.calls} and {args.round}")
    if args.python and args.fmi != 2:
        parser.error("--python compares FMI 2.0 FMUs: the Python flavour has no FMI 3.0 FMU")
    seconds = math.inf if args.minutes is None else 60.0 * args.minutes / len(models)
    print(f"FMI {args.fmi}.0, up to {args.sequences} sequences of up to {args.calls} calls "
          f"per FMU" + (f", {args.minutes} min" if args.minutes else ""), flush=True)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fmi_fuzz_") as tmp:
        results = []
        for name in models:
            native = build_native_fmu(name, Path(tmp) / "native")
            if args.fmi == 3:
                machine = make_machine3(build_native3_fmu(name, Path(tmp) / "native3"),
                                        None if args.no_twin else native)
            else:
                python = None
                if args.python:
                    from cosim.build.fmus import build_fmu

                    python = build_fmu(name, Path(tmp) / "python")
                machine = make_machine(native, python)
            results.append(fuzz(name, machine, args.sequences, args.calls, seconds,
                                args.round))
    ok = all(r[0] for r in results)
    print(f"total FMI {args.fmi}.0: {sum(r[1] for r in results)} sequences in "
          f"{time.perf_counter() - start:.0f} s; {'no failing sequence' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
