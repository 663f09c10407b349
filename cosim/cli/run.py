"""``cosim run``: one co-simulation, ``OUT/result.csv``, ``OUT/metrics.json`` and a summary."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cosim import defaults
from cosim.cli.common import (EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, add_experiment_options,
                              experiment_from, fmu_paths)
from cosim.cli.settings import parse_settings
from cosim.engine.controllers import CONTROLLER_PRESETS, make_controller, scalar_diagnostics
from cosim.engine.master import run
from cosim.engine.point import point_fmus
from cosim.engine.results import json_ready


def add_parser(subparsers):
    p = subparsers.add_parser("run", help="run one co-simulation and write result.csv and "
                                          "metrics.json")
    p.add_argument("--controller", default=defaults.CONTROLLER, choices=tuple(CONTROLLER_PRESETS),
                   help="controller: passive (U = 0), ft (the paper's finite-time law), emod, "
                        "sigma, gradient, frozen, nocomp (ft without delay compensation); the "
                        "baselines skyhook, groundhook, hybrid, lqr (with a state predictor over "
                        f"the delay), lqr-nopredict (default: {defaults.CONTROLLER})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="set a controller FMU parameter, e.g. --set Gamma=80 or --set c_sky=3000, "
                        "or an LQR weight, e.g. --set lqr_q_stroke=100 (repeatable)")
    add_experiment_options(p)
    p.add_argument("--record-weights", action="store_true",
                   help="record the 64 FLS weights W_hat[i] in result.csv (default: only their "
                        "norm W_norm and the other diagnostics)")
    p.add_argument("--out", default="out",
                   help="output folder (default: out; the FMUs are built into OUT/fmus)")
    return cmd_run


def cmd_run(args) -> int:
    out = Path(args.out)
    experiment = experiment_from(args)  # checked before any FMU is built
    road = experiment.road
    settings = parse_settings(args.set)
    fmus = fmu_paths(args.fmu_dir, out, point_fmus(args.controller))
    controller = make_controller(args.controller, fmus, args.delay, settings)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "result.csv"
    outputs = None if args.record_weights else scalar_diagnostics(args.controller)
    result = run(fmus["QuarterCarPlant"], experiment, controller=controller, csv_path=csv_path,
                 keep_in_memory=False, controller_outputs=outputs)
    metrics = dict(result.metrics)
    metrics.update(controller=args.controller, road=road.name, delay=args.delay, step=args.step,
                   stop_time=args.stop_time, speed=args.speed)
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(json_ready(metrics), indent=2, allow_nan=False) + "\n")
    print(f"{args.controller} on {road.name}, tau = {args.delay * 1e3:g} ms, h = {args.step:g} s: "
          f"{result.message}")
    print(f"  body displacement  rms {metrics['body_displacement_rms']:.4g} m, "
          f"peak {metrics['body_displacement_peak']:.4g} m")
    print(f"  body acceleration  rms {metrics['body_acceleration_rms']:.4g} m/s2, "
          f"peak {metrics['body_acceleration_peak']:.4g} m/s2")
    print(f"  ISO 2631 W_k rms   {metrics['body_acceleration_wk_rms']:.4g} m/s2, "
          f"VDV {metrics['vdv']:.4g} m/s1.75")
    print(f"  suspension stroke  peak {metrics['suspension_stroke_peak']:.4g} m; "
          f"tire-load ratio peak {metrics['tire_load_ratio_peak']:.4g}")
    print(f"  actuator force     rms {metrics['actuator_force_rms']:.4g} N, "
          f"peak {metrics['actuator_force_peak']:.4g} N")
    if result.diverged:
        print(f"  DIVERGED at t = {result.diverged_time:.6g} s")
    print(f"wrote {csv_path} and {metrics_path}")
    if not result.success:
        if result.message.startswith("interrupted"):
            return EXIT_INTERRUPTED
        print(f"error: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
