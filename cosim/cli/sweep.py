"""``cosim sweep``: many co-simulation runs over a grid or a list of settings, on Dask.

The specification format is in :mod:`cosim.sweep` and ``docs/sweeps.md``.
Writes ``OUT/runs.csv`` (one row per run), ``OUT/sweep.png``, ``OUT/summary.csv``
(with ``--summary-over`` or a ``[summary]`` section) and ``OUT/sweep.json``.
``--vehicle full`` (or ``vehicle = "full"`` in the file) sweeps the full vehicle, the run's
controller at each corner (:mod:`cosim.sweep.kinds`), its FMU found or built as ``cosim run
--vehicle full`` finds it (:func:`cosim.cli.run_vehicle.vehicle_fmu`).
Exit status: 0 when every run completed (diverged runs included), 1 when a run
failed (its row says why), 2 for a bad specification (before any run), 130 when
interrupted (the runs done so far are written).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from cosim.cli.common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    add_fmu_options,
    add_quiet_option,
    add_worker_options,
    check_writable,
    fmu_paths,
    show_progress,
    subcommand_parser,
    warm_up_plotting,
)
from cosim.cli.run_vehicle import vehicle_fmu
from cosim.cli.settings import parse_sweep_values, parse_value, split_assignment
from cosim.engine.results import json_ready
from cosim.sweep.checks import required_fmus, validate
from cosim.sweep.execute import run_sweep
from cosim.sweep.kinds import FULL_VEHICLE, RUN_KINDS
from cosim.sweep.plot import plot_sweep
from cosim.sweep.spec import SweepSpec, SweepSpecError, expand, load_spec, with_overrides
from cosim.sweep.table import summary_rows, write_runs, write_summary

HELP = "run many co-simulations over a grid or list of settings (Dask)"
DESCRIPTION = """\
Run one co-simulation per point of a sweep, in parallel on Dask.

Writes OUT/runs.csv (one row of metrics per run), OUT/sweep.png and OUT/sweep.json.
Keys: road, controller, delay, speed, seed, stop_time, step, plant.NAME (a plant FMU
parameter) or a controller FMU parameter (Gamma, L, k_s, ...). Every value is checked
before any run starts. --vehicle full: the full vehicle, the controller at each corner,
its metrics per corner and for the body. See docs/sweeps.md."""
EXAMPLES = """\
  cosim sweep examples/delay_margin.toml
  cosim sweep --grid delay=0:0.1:0.02 --grid controller=ft,nocomp --set road=iso8608-C
  cosim sweep --grid seed=0:19 --set road=iso8608-D --summary-over seed --workers 2
  cosim sweep --vehicle full --grid controller=passive,ft --grid speed=10,20 --set stop_time=1"""


def add_parser(subparsers):
    """Add the ``sweep`` subcommand to ``subparsers``; return its handler."""
    p = subcommand_parser(subparsers, "sweep", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("spec", nargs="?", default=None, metavar="SPEC.toml",
                   help="sweep specification file (TOML); options below add to it")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a fixed value for every run, e.g. --set road=iso8608-C (repeatable)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="values to combine with every other grid key, e.g. --grid delay=0,0.02 "
                        "or an inclusive range --grid seed=0:19 / delay=0:0.1:0.02 (repeatable)")
    p.add_argument("--zip", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="values taken together with the other --zip lists of the same length "
                        "(repeatable)")
    p.add_argument("--vehicle", choices=tuple(RUN_KINDS), default=None,
                   help="quarter: the quarter car; full: the full-vehicle plant with the "
                        "controller at each corner (default: the file's vehicle key, else "
                        "quarter)")
    p.add_argument("--metric", default=None, metavar="NAME",
                   help="metric of the plot (default: body_acceleration_wk_rms; "
                        "vibration_total_value with --vehicle full)")
    p.add_argument("--x", default=None, metavar="KEY",
                   help="key on the plot's x axis (default: the first grid key)")
    p.add_argument("--y", default=None, metavar="KEY",
                   help="key on the plot's y axis, for a heat map (default: none)")
    p.add_argument("--log", action="store_true", default=None,
                   help="logarithmic colour scale or y axis")
    p.add_argument("--summary-over", action="append", default=[], metavar="NAME",
                   help="replicate key (e.g. seed): write summary.csv with mean, std, min and "
                        "max over it (repeatable)")
    add_worker_options(p, "runs")
    p.add_argument("--out", default="sweep", metavar="DIR",
                   help="output folder (default: sweep)")
    add_fmu_options(p)
    add_quiet_option(p)
    p.add_argument("--dry-run", action="store_true",
                   help="check the specification and list the runs, without running them")
    return cmd_sweep


def spec_with_options(spec: SweepSpec | None, *, sets=(), grids=(), zips=(), metric=None,
                      x=None, y=None, log=None, summary_over=(), vehicle=None) -> SweepSpec:
    """``spec`` (or nothing) with the command line's ``--set``, ``--grid`` and ``--zip``
    items (``"NAME=..."`` strings) and plot options on top; every malformed item is
    reported at once."""
    problems: list[str] = []
    parsed = {}
    for option, items in (("--set", sets), ("--grid", grids), ("--zip", zips)):
        values = parsed[option] = {}
        for item in items:
            pair = split_assignment(option, item, problems)
            if pair is not None:
                name, text = pair
                values[name] = (parse_value(text) if option == "--set"
                                else parse_sweep_values(option, text))
    if problems:
        raise SweepSpecError(problems, spec.source if spec is not None else "on the command line")
    return with_overrides(spec, sets=parsed["--set"], grids=parsed["--grid"],
                          zips=parsed["--zip"], plot={"metric": metric, "x": x, "y": y,
                                                      "log": log}, summary_over=summary_over,
                          vehicle=vehicle)


def build_spec(args) -> SweepSpec:
    """The :class:`cosim.sweep.spec.SweepSpec` of the file and options, validated."""
    spec = load_spec(args.spec) if args.spec else None
    if spec is None and not (args.set or args.grid or args.zip):
        raise SweepSpecError(["Give a specification file or at least one --set, --grid or "
                              "--zip option."], "on the command line")
    spec = spec_with_options(spec, sets=args.set, grids=args.grid, zips=args.zip,
                             metric=args.metric, x=args.x, y=args.y, log=args.log,
                             summary_over=args.summary_over,
                             vehicle=getattr(args, "vehicle", None))
    validate(spec)
    return spec


def cmd_sweep(args) -> int:
    """Run the sweep of ``args`` and write its outputs (see the module docstring)."""
    spec = build_spec(args)
    out = Path(args.out)
    if not args.dry_run:
        check_writable(out)
    if args.dry_run:
        runs = expand(spec)
        print(f"{len(runs)} runs; swept: {', '.join(spec.swept) or 'nothing'}")
        for run in runs:
            print(f"  {run.index}: " + ", ".join(f"{k}={v}" for k, v in run.settings))
        return EXIT_OK
    fmus = sweep_fmus(spec, args, out)
    verbose = getattr(args, "verbose", False)
    if not verbose:  # the scheduler's and workers' chatter; failed runs are in the table
        logging.getLogger("distributed").setLevel(logging.ERROR)
    warm_up_plotting()
    result = run_sweep(spec, fmus, scheduler=args.scheduler, workers=args.workers,
                       progress=show_progress(args),
                       worker_log_level=logging.INFO if verbose else logging.CRITICAL)
    out.mkdir(parents=True, exist_ok=True)
    written = [write_runs(result, out / "runs.csv"), plot_sweep(result, out / "sweep.png")]
    if spec.summary.over:
        written.append(write_summary(result, out / "summary.csv"))
    n = len(result.runs)
    done = n - result.n_not_run
    rate = done / result.run_s if result.run_s > 0 else float("nan")
    info = {"spec": spec.to_dict(), "source": spec.source, "runs": n,
            "failed": result.n_errors, "diverged": result.n_diverged,
            "not_run": result.n_not_run, "workers": result.n_workers,
            "scheduler": args.scheduler or "local", "elapsed_s": result.elapsed_s,
            "run_s": result.run_s, "runs_per_s": rate, "interrupted": result.interrupted}
    (out / "sweep.json").write_text(json.dumps(json_ready(info), indent=2) + "\n")
    written.append(out / "sweep.json")
    if not args.quiet:
        _summary(spec, result, rate, written)
    if result.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_FAILED if result.n_errors else EXIT_OK


def sweep_fmus(spec: SweepSpec, args, out: Path) -> dict:
    """``{model identifier: path}`` of the FMUs the sweep's runs load: prebuilt in
    ``--fmu-dir`` or built into ``OUT/fmus``, of the flavour of ``--fmus``; the full
    vehicle's plant as ``cosim run --vehicle full`` finds it."""
    names = required_fmus(spec)
    if spec.kind is not FULL_VEHICLE:
        return fmu_paths(args.fmu_dir, out, names, args.fmus, args.fmi)
    controllers = [n for n in names if n != FULL_VEHICLE.plant_fmu]
    fmus = {FULL_VEHICLE.plant_fmu: vehicle_fmu(args.fmu_dir, out, args.fmus, args.fmi)}
    if controllers:
        fmus.update(fmu_paths(args.fmu_dir, out, controllers, args.fmus, args.fmi))
    return fmus


def _summary(spec: SweepSpec, result, rate: float, written: list) -> None:
    """What the sweep did, on standard output."""
    n = len(result.runs)
    done = n - result.n_not_run
    count = f"{n}" if done == n else f"{done} of {n}"
    not_run = f", {result.n_not_run} not run (interrupted)" if result.n_not_run else ""
    print(f"{count} runs on {result.n_workers} worker(s) in {result.elapsed_s:.1f} s "
          f"({result.run_s:.1f} s running, {rate:.2f} runs/s): {result.n_diverged} diverged, "
          f"{result.n_errors} failed{not_run}")
    if spec.summary.over:
        _, rows = summary_rows(result)
        metric = (list(spec.summary.metrics) or [spec.metric])[0]
        keys = [k for k in spec.swept if k not in spec.summary.over]
        for row in rows:
            group = ", ".join(f"{k}={row[k]}" for k in keys) or "all runs"
            mean, std = row[f"{metric}_mean"], row[f"{metric}_std"]
            spread = f" ± {std:.4g}" if std is not None else ""
            value = f"{mean:.4g}{spread}" if mean is not None else "n/a"
            print(f"  {group}: {metric} = {value} (n = {row['n_used']} of {row['n_runs']})")
    print("wrote " + ", ".join(str(p) for p in written))
