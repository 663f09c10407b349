"""What ``cosim tune`` costs, and how it scales with Dask workers.

A small fixed tuning -- the paper's controller (ft), the default scenario (ISO 8608 C,
20 m/s, 10 s runs from rest, tau = 40 ms, three delays per trial), ``--trials`` trials in
batches of ``--batch``, sampler seed 0 -- run on a local cluster of 1 and of 2 workers,
interleaved ``--repeats`` times. Printed per run: trials, runs (references included), the
wall time (starting the cluster and sending the FMUs included), the time waiting for the
batches, runs per second and how busy the workers were (the runs' own time over the
waiting time and workers: a batch waits for its slowest run); then the best of the
repeats and the scaling ratio (wall time on 1 worker over wall time on N). The trials of
every run are checked to be identical (the result must not depend on the workers).

    python benchmarks/tune_scaling.py [--trials 20] [--batch 10] [--workers 1 2] [--repeats 1]
"""

from __future__ import annotations

import argparse
import multiprocessing
import tempfile


def _fingerprint(result) -> list:
    return [(t.number, tuple(sorted(t.gains.items())),
             tuple(sorted((k, repr(v)) for k, v in t.evaluation.metrics.items())))
            for t in result.trials]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=20, help="trials (default 20)")
    parser.add_argument("--batch", type=int, default=10, help="trials per batch (default 10)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                        help="worker counts to measure (default: 1 2)")
    parser.add_argument("--repeats", type=int, default=1,
                        help="repetitions, interleaved over the worker counts (default 1)")
    args = parser.parse_args(argv)

    import optuna

    from cosim.build import build_fmu
    from cosim.engine.point import POINT_FMUS
    from cosim.tuning.search import TuningSetup, tune

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    setup = TuningSetup(trials=args.trials, batch=args.batch, seed=0)
    walls: dict[int, list[float]] = {n: [] for n in args.workers}
    reference = None
    with tempfile.TemporaryDirectory(prefix="cosim_tune_bench_") as tmp:
        fmus = {name: str(build_fmu(name, tmp)) for name in POINT_FMUS}
        sc = setup.scenario
        print(f"tuning of ft: {args.trials} trials in batches of {args.batch}, {sc.road} at "
              f"{sc.speed:g} m/s, {sc.stop_time:g} s runs, tau = {sc.delay * 1e3:g} ms, "
              f"3 delays per trial; {multiprocessing.cpu_count()} CPUs")
        for repeat in range(args.repeats):
            for n in args.workers:
                result = tune(setup, fmus, workers=n)
                fingerprint = _fingerprint(result)
                if reference is None:
                    reference = fingerprint
                assert fingerprint == reference, "the trials depend on the number of workers"
                walls[n].append(result.wall_s)
                busy = result.busy_s / (result.run_s * result.n_workers)
                print(f"  #{repeat + 1} {n} worker(s): {len(result.trials)} trials, "
                      f"{result.n_runs} runs, {result.wall_s:.1f} s wall "
                      f"({result.run_s:.1f} s waiting for batches, "
                      f"{result.n_runs / result.run_s:.2f} runs/s, workers busy {busy:.0%}), "
                      f"{len(result.feasible)} feasible", flush=True)
    best = {n: min(w) for n, w in walls.items()}
    base = min(args.workers)
    print(f"best of {args.repeats}: " + ", ".join(f"{n} worker(s) {best[n]:.1f} s"
                                                 for n in args.workers))
    for n in args.workers:
        if n != base:
            print(f"  scaling {n} vs {base} worker(s): {best[base] / best[n]:.2f}x "
                  f"(ideal {n / base:g}x); the trials are identical")


if __name__ == "__main__":
    main()
