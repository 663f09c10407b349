"""Fresh-process stress test of the FMUs at host exit (checklist item 30).

Runs a small ``fmpy.ssp`` closed loop (the four FMUs of ``cosim export-ssp`` in fmpy's SSP
master) and a short ``cosim run`` in many fresh processes each, and counts the processes
that did not exit cleanly: killed by a signal (an abort from glibc's heap checks is
SIGABRT), or a heap-corruption message on stderr. With the exit fix of
``cosim.build.exit_fix`` both counts must be 0; ``--stock`` builds the FMUs without it, to
measure what the fix prevents.

    python benchmarks/exit_stress.py [--runs 200] [--workers 2] [--stock]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

_SSP_SCRIPT = """
import sys
from fmpy.ssp.simulation import simulate_ssp
result = simulate_ssp(sys.argv[1], stop_time=0.1, step_size=0.001)
assert len(result) >= 100, len(result)
"""
_CORRUPTION = ("corrupted", "double free", "free(): invalid", "malloc(): ", "Segmentation")


def build(folder: Path, stock: bool) -> dict[str, Path]:
    import importlib

    from cosim.build.fmus import FMU_SOURCES, build_script

    fmus = {}
    for name, source in FMU_SOURCES.items():
        module = importlib.import_module(source.module)
        fmus[name] = build_script(Path(module.__file__), getattr(module, name), source, folder,
                                  exit_fix=not stock)
    return fmus


def one(cmd: list[str], cwd: Path) -> tuple[int, str]:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)
    return proc.returncode, proc.stderr


def stress(label: str, make_cmd, runs: int, workers: int, tmp: Path) -> dict:
    start = time.perf_counter()
    outcomes = []

    def job(i: int):
        folder = tmp / f"{label}_{i}"
        folder.mkdir()
        return one(make_cmd(folder), folder)

    with ThreadPoolExecutor(workers) as pool:
        outcomes = list(pool.map(job, range(runs)))
    wall = time.perf_counter() - start
    signalled = sum(1 for rc, _ in outcomes if rc < 0)
    corrupted = sum(1 for _, err in outcomes if any(c in err for c in _CORRUPTION))
    failed = sum(1 for rc, _ in outcomes if rc != 0)
    example = next((err[-400:] for rc, err in outcomes if rc != 0), "")
    return {"label": label, "runs": runs, "failed": failed, "signalled": signalled,
            "corrupted": corrupted, "wall": wall, "example": example}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=200, help="fresh processes per host")
    parser.add_argument("--workers", type=int, default=2, help="processes at a time")
    parser.add_argument("--stock", action="store_true",
                        help="build the FMUs without the exit fix (to see what it prevents)")
    args = parser.parse_args(argv)
    from cosim.engine.experiment import Experiment
    from cosim.interop.ssp import export_ssp, loop_spec
    from cosim.roads import BumpRoad

    with tempfile.TemporaryDirectory(prefix="exit_stress_") as tmp:
        tmp = Path(tmp)
        fmus = build(tmp / "fmus", args.stock)
        exp = Experiment(road=BumpRoad(), stop_time=0.1)
        ssp = export_ssp(tmp / "loop.ssp", loop_spec(exp), fmus)
        ssp_cmd = lambda folder: [sys.executable, "-c", _SSP_SCRIPT, str(ssp)]  # noqa: E731
        run_cmd = lambda folder: [sys.executable, "-m", "cosim", "run",  # noqa: E731
                                  "--stop-time", "0.2", "--fmu-dir", str(tmp / "fmus"),
                                  "--out", str(folder / "out")]
        rows = [stress("fmpy.ssp", ssp_cmd, args.runs, args.workers, tmp),
                stress("cosim run", run_cmd, args.runs, args.workers, tmp)]
    kind = "stock pythonfmu library (no exit fix)" if args.stock else "with the exit fix"
    print(f"Fresh processes, FMUs built {kind}:")
    print(f"{'host':<10} {'runs':>5} {'failed':>7} {'signal':>7} {'heap msg':>9} {'wall s':>7}")
    for r in rows:
        print(f"{r['label']:<10} {r['runs']:>5} {r['failed']:>7} {r['signalled']:>7} "
              f"{r['corrupted']:>9} {r['wall']:>7.1f}")
    for r in rows:
        if r["example"]:
            print(f"\nfirst failure of {r['label']}:\n{r['example']}")
    return 0 if args.stock or all(r["failed"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
