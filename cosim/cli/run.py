"""``cosim run``: one co-simulation; ``OUT/result.csv`` (or ``.mf4``, ``.npz``),
``OUT/metrics.json`` with the run's complete provenance, ``OUT/run.png`` and a summary.

Every setting is checked before any FMU is built (:meth:`cosim.engine.point.RunPoint.
problems`): a mistake exits with status 2, one message listing every problem, and writes
nothing. ``--from OUT/metrics.json`` repeats a run bit for bit: every setting and FMU
parameter is taken from the file, any option given beside it wins.
"""

from __future__ import annotations

import json
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from cosim import defaults
from cosim.cli.common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    add_experiment_options,
    add_output_options,
    check_fmi,
    check_writable,
    fmu_paths,
    subcommand_parser,
    warm_up_plotting,
)
from cosim.cli.run_options import (
    default_stop_time,
    output_problems,
    partial_note,
    progress_bar,
    read_record,
    recorded_vehicle,
    repeats,
    resolve_options,
    road_file_record,
    run_record,
)
from cosim.cli.run_vehicle import cmd_run_vehicle
from cosim.cli.settings import parse_settings
from cosim.engine.controllers import CONTROLLER_PRESETS, SCALAR_DIAGNOSTICS, fmu_of
from cosim.engine.envelope import Envelope, stride_for
from cosim.engine.outputs import FILE_NAMES, open_outputs
from cosim.engine.parameters import parameter_defaults
from cosim.engine.point import PLANT_FMU, PLANT_PREFIX, RunPoint, point_fmus, run_point
from cosim.engine.results import json_ready
from cosim.errors import ConfigurationError, SettingsError
from cosim.study.run_figure import plot_runs, view

HELP = "run one co-simulation and write its result, metrics and picture"
DESCRIPTION = """\
Run one co-simulation of the quarter-car plant and a controller FMU (or none: passive).

Writes OUT/result.csv (or .mf4, .npz), OUT/metrics.json (the metrics and the run's complete
provenance) and OUT/run.png. Every setting is checked before any FMU is built; a mistake
exits with status 2 and writes nothing. With --vehicle full: the full-vehicle plant with the
controller at each corner, the same files (metrics.json: the body's ISO 2631-1 comfort and
each corner's metrics; run.png: heave, pitch, roll and the four corners)."""
EXAMPLES = """\
  cosim run                                        the paper's controller on the bump, 5 s
  cosim run --controller passive --road iso8608-C --speed 20 --stop-time 30 --set plant.x1_0=0
  cosim run --set Gamma=80 --set L=0.06 --format csv --format mdf4
  cosim run --from out/metrics.json --out again    repeat a run bit for bit
  cosim run --vehicle full --stop-time 2 --out car the full vehicle, ft at each corner"""


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "run", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--controller", default=None, choices=tuple(CONTROLLER_PRESETS),
                   help="passive (U = 0), ft (the paper's finite-time law), emod, sigma, "
                        "gradient, frozen, nocomp (ft without delay compensation); the "
                        "baselines skyhook, groundhook, hybrid, lqr (with a state predictor over "
                        f"the delay), lqr-nopredict (default: {defaults.CONTROLLER})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a controller parameter (--set Gamma=80, --set c_sky=3000), an LQR "
                        "weight (--set lqr_q_stroke=100) or, with plant., a plant parameter "
                        "(--set plant.x1_0=0) (repeatable)")
    add_experiment_options(p, stop_time_default=None, detect=True)
    p.add_argument("--record-weights", action="store_true", default=None,
                   help="record the 64 FLS weights W_hat[i] too (default: only their norm "
                        "W_norm and the other diagnostics)")
    add_output_options(p, default_out="out")
    p.add_argument("--vehicle", choices=("quarter", "full"), default=None,
                   help="quarter: the quarter car; full: the full-vehicle plant with the "
                        "controller at each corner, see docs/results.md (default: the "
                        "--from run's, else quarter)")
    p.add_argument("--from", dest="from_file", default=None, metavar="METRICS_JSON",
                   help="repeat the run recorded in a metrics.json: its settings and FMU "
                        "parameters, the options given here on top")
    return cmd_run


def _recorded(path: str | None) -> tuple[dict, dict]:
    """``(options, parameters)`` recorded in a metrics.json written by ``cosim run``."""
    if path is None:
        return {}, {}
    record = read_record(path)
    if recorded_vehicle(path) == "full":
        raise ConfigurationError(f"--from {path}: it records a --vehicle full run, not a "
                                 f"quarter-car one; give --vehicle full, or no --vehicle.")
    try:
        options = {k: v["value"] for k, v in record["settings"].items()}
        fmus = {"plant": PLANT_FMU, "controller": fmu_of(options["controller"])}
        parameters = {group: {k: v["value"] for k, v in values.items()
                              if repeats(v, parameter_defaults(fmus[group]).get(k))}
                      for group, values in record["parameters"].items()}
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigurationError(f"--from {path}: not a metrics.json written by cosim run "
                                 f"({type(exc).__name__}: {exc}).") from None
    return options, parameters


def _resolve(args) -> tuple[dict, dict]:
    """``(values, sources)`` of every option: given here, recorded (--from), or default."""
    return resolve_options(args, _recorded(args.from_file)[0])


def _point(args, values: dict) -> tuple[RunPoint, dict, list[str]]:
    """The run point of the options and settings, where each FMU parameter setting came
    from (``--set`` or ``--from FILE``), and the problems found making them."""
    problems = []
    try:
        settings = parse_settings(args.set)
    except ConfigurationError as exc:
        settings, problems = {}, [str(exc)]
    _, recorded = _recorded(args.from_file)
    controller = dict(recorded.get("controller", {}))
    plant = dict(recorded.get("plant", {}))
    sources = {"controller": dict.fromkeys(controller, f"--from {args.from_file}"),
               "plant": dict.fromkeys(plant, f"--from {args.from_file}")}
    for name, value in settings.items():
        group, target = ("plant", plant) if name.startswith(PLANT_PREFIX) else \
            ("controller", controller)
        name = name.removeprefix(PLANT_PREFIX) if group == "plant" else name
        target[name] = value
        sources[group][name] = "--set"
    point = RunPoint(road=values["road"], controller=values["controller"],
                     delay=values["delay"], speed=values["speed"], seed=values["seed"],
                     stop_time=values["stop_time"], step=values["step"],
                     parameters=tuple(controller.items()), plant_parameters=tuple(plant.items()),
                     lateral_offset=values["lateral_offset"], past_end=values["road_past_end"])
    return point, sources, problems


def _road_record(point: RunPoint, road) -> dict:
    record = {"spec": point.road, "name": road.name, "label": road.label, "seed": point.seed,
              "speed": point.speed,
              "lateral_offset": point.lateral_offset}
    return record | road_file_record(point.road)


def cmd_run(args) -> int:
    check_fmi(args.fmus, args.fmi)  # a contradiction of two options: one line, at once
    args.vehicle = getattr(args, "vehicle", None) or recorded_vehicle(args.from_file) \
        or "quarter"
    if args.vehicle == "full":
        return cmd_run_vehicle(args)
    values, sources = _resolve(args)
    problems = []
    try:
        default_stop_time(values, sources)
    except ConfigurationError as exc:
        problems.append(str(exc))
        values["stop_time"] = values["stop_time"] or defaults.STOP_TIME
    point, setting_sources, found = _point(args, values)
    problems += found + point.problems() + output_problems(values["format"])
    out = Path(args.out)
    try:
        check_writable(out)
    except ConfigurationError as exc:
        problems.append(str(exc))
    if problems:
        raise SettingsError(list(dict.fromkeys(problems)), "The run's settings")
    started, wall = datetime.now(UTC), time.perf_counter()
    fmus = fmu_paths(args.fmu_dir, out, point_fmus(point.controller), args.fmus, args.fmi)
    experiment = point.experiment()
    record = run_record(values, sources, point.effective_parameters(setting_sources), fmus,
                        _road_record(point, experiment.road), started)
    envelope = None

    def accumulators(columns):
        nonlocal envelope
        envelope = Envelope(columns, stride_for(experiment.n_steps + 1), point.step)
        return [envelope] if values["plot"] else []

    out.mkdir(parents=True, exist_ok=True)
    if values["plot"]:
        warm_up_plotting()
    bar, progress = progress_bar(args, point.stop_time)
    try:
        result = run_point(point, fmus, keep_in_memory=False,
                           controller_outputs=None if values["record_weights"]
                           else SCALAR_DIAGNOSTICS,
                           outputs=lambda c, u, d: open_outputs(out, values["format"], c, u, d,
                                                                json_ready(record)),
                           progress=progress, accumulators=accumulators)
    finally:
        bar.close()
    record["provenance"]["wall_time_s"] = time.perf_counter() - wall
    metrics = {**result.metrics, **record}
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(json_ready(metrics), indent=2, allow_nan=False) + "\n")
    written = [out / FILE_NAMES[f] for f in dict.fromkeys(values["format"])] + [metrics_path]
    if values["plot"] and envelope is not None:
        units = {**result.units, "time": "s"}
        written.append(plot_runs([view(point.controller, envelope, units)], out / "run.png",
                                 title=f"{point.controller} on {experiment.road.label}, tau = "
                                       f"{point.delay * 1e3:g} ms, h = {point.step:g} s",
                                 note=partial_note(result, point.stop_time)))
    if not args.quiet:
        _summary(point, experiment, metrics, sources, result, written)
    if not result.success:
        if result.message.startswith("interrupted"):
            return EXIT_INTERRUPTED
        print(f"error: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _summary(point, experiment, metrics, sources, result, written) -> None:
    follows = " (the road's duration)" if sources["stop_time"].endswith("duration") else ""
    print(f"{point.controller} on {experiment.road.label}, tau = {point.delay * 1e3:g} ms, "
          f"h = {point.step:g} s, {point.stop_time:g} s{follows}: {result.message}")
    m = metrics
    print(f"  body displacement  rms {m['body_displacement_rms']:.4g} m, "
          f"peak {m['body_displacement_peak']:.4g} m")
    print(f"  body acceleration  rms {m['body_acceleration_rms']:.4g} m/s2, "
          f"peak {m['body_acceleration_peak']:.4g} m/s2")
    print(f"  ISO 2631 W_k rms   {m['body_acceleration_wk_rms']:.4g} m/s2, "
          f"VDV {m['vdv']:.4g} m/s^1.75")
    print(f"  suspension stroke  peak {m['suspension_stroke_peak']:.4g} m; "
          f"tire-load ratio peak {m['tire_load_ratio_peak']:.4g}")
    print(f"  actuator force     rms {m['actuator_force_rms']:.4g} N, "
          f"peak {m['actuator_force_peak']:.4g} N")
    if result.diverged:
        print(f"  DIVERGED at t = {result.diverged_time:.6g} s")
    print(f"wrote {', '.join(str(p) for p in written)}")
