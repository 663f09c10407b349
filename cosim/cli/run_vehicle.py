"""``cosim run --vehicle full``: the full vehicle with the same controller at each corner
(:func:`cosim.engine.vehicle_run.run_vehicle`): ``OUT/result.csv`` (or ``.mf4``, ``.npz``)
of the vehicle's columns, ``OUT/metrics.json`` (:mod:`cosim.metrics.vehicle`: the body's
ISO 2631-1 comfort, each corner's quarter-car metrics, and the run's set-up and
provenance), ``OUT/run.png`` (:mod:`cosim.study.vehicle_figure`) and a summary.

The options of ``cosim run``, with the quarter car's defaults and sources: the experiment
(road, seed, lateral offset, speed, delay, step, stop time), ``--controller``, ``--set``
(controller parameters, ``plant.NAME`` for the vehicle's), ``--record-weights``,
``--format``, ``--no-plot``, ``--road-past-end``, ``--out``, ``--fmu-dir``, ``--fmus`` (the
vehicle's flavour too), ``-q``, and ``--from OUT/metrics.json`` of a vehicle run, which
repeats it bit for bit (the quarter car's rule: every setting and every FMU parameter that
was set, the options given beside it on top), ``--fmi 3`` (the FMI 3.0 variants of the
native vehicle plant and controllers). Every setting is checked before anything is built or
written. Ctrl-C keeps
the rows and the metrics of what ran, marks them interrupted (``success`` false, the
``message`` "interrupted at t = ..."; the figure's title) and exits with 130.
"""

from __future__ import annotations

import json
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from cosim import defaults
from cosim.build.native import native_supported
from cosim.build.vehicle import build_vehicle_fmu
from cosim.cli.common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    check_fmi,
    check_writable,
    fmu_paths,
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
from cosim.cli.settings import parse_settings
from cosim.engine.controllers import fmu_of
from cosim.engine.outputs import FILE_NAMES, open_outputs
from cosim.engine.parameters import parameter_defaults
from cosim.engine.point import RunPoint
from cosim.engine.results import json_ready
from cosim.engine.vehicle_run import VEHICLE_FMU, run_vehicle, vehicle_experiment
from cosim.errors import ConfigurationError, SettingsError
from cosim.roads.vehicle import CORNERS
from cosim.study.vehicle_figure import plot_vehicle_run, vehicle_envelope
from fmu_vehicle.vehicle_ride_plant_slave import VehicleRidePlant


def _recorded(path: str | None) -> tuple[dict, dict, dict]:
    """``(options, controller parameters, plant parameters)`` to repeat from the vehicle
    run recorded in a metrics.json (``--from``; the controller's are those of the front
    left corner, every corner having the same)."""
    if path is None:
        return {}, {}, {}
    record = read_record(path)
    if recorded_vehicle(path) != "full":
        raise ConfigurationError(f"--from {path}: it records a quarter-car run, not a "
                                 f"--vehicle full one; leave out --vehicle full.")
    try:
        options = {k: v["value"] for k, v in record["settings"].items() if k != "vehicle"}
        model = fmu_of(options["controller"])
        defaults_of = parameter_defaults(model) if model else {}
        corner = record["parameters"]["controller"].get(CORNERS[0], {})
        controller = {k: v["value"] for k, v in corner.items()
                      if repeats(v, defaults_of.get(k))}
        plant_defaults = {n: v["value"] for n, v in _plant_parameters({}, {}).items()}
        plant = {k: v["value"] for k, v in record["parameters"]["plant"].items()
                 if repeats(v, plant_defaults.get(k))}
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigurationError(f"--from {path}: not a metrics.json of cosim run --vehicle "
                                 f"full ({type(exc).__name__}: {exc}).") from None
    return options, controller, plant


def vehicle_fmu(fmu_dir, out: Path, flavour: str | None, fmi: str = "2") -> Path:
    """``VehicleRidePlant.fmu`` as :func:`cosim.cli.common.fmu_paths` chooses the quarter
    car's plant: prebuilt in ``fmu_dir`` (the native one in ``fmu_dir/native``, taken where
    it is there unless ``--fmus python``), else built from source into ``OUT/fmus`` (native
    where a C compiler is found, unless ``--fmus python``). ``fmi`` "3": the native FMI 3.0
    variant, in ``fmu_dir/native-fmi3`` or built into ``OUT/fmus/native-fmi3``."""
    check_fmi(flavour, fmi)
    if fmi == "3":
        if fmu_dir is None:
            why = native_supported()
            if why:
                raise ConfigurationError(f"--fmi 3: {why}")
            return build_vehicle_fmu(out / "fmus" / "native-fmi3", "native", fmi=3)
        path = Path(fmu_dir) / "native-fmi3" / f"{VEHICLE_FMU}.fmu"
        if not path.is_file():
            raise ConfigurationError(f"Prebuilt FMU not found: {path}; build it with "
                                     f"cosim build --vehicle full --fmus native --fmi 3 "
                                     f"--out {fmu_dir}.")
        return path
    if fmu_dir is not None:
        native = Path(fmu_dir) / "native" / f"{VEHICLE_FMU}.fmu"
        use_native = flavour == "native" or (flavour is None and native.is_file())
        path = native if use_native else Path(fmu_dir) / f"{VEHICLE_FMU}.fmu"
        if not path.is_file():
            how = "native" if use_native else "python"
            raise ConfigurationError(f"Prebuilt FMU not found: {path}; build it with "
                                     f"cosim build --vehicle full --fmus {how} --out "
                                     f"{fmu_dir}.")
        return path
    why = native_supported() if flavour != "python" else "--fmus python"
    if flavour == "native" and why:
        raise ConfigurationError(f"--fmus native: {why}")
    if not why:
        return build_vehicle_fmu(out / "fmus" / "native", flavour="native")
    return build_vehicle_fmu(out / "fmus")


def _corner_parameters(values: dict, controller: dict, sources: dict) -> dict:
    """Every controller FMU parameter of each corner with its value and source (``sources``
    of those set), as the quarter car's ``metrics.json`` has them
    (:meth:`RunPoint.effective_parameters`)."""
    point = RunPoint(controller=values["controller"], delay=values["delay"],
                     parameters=tuple(controller.items()))
    one = point.effective_parameters({"controller": sources})
    return {c: one.get("controller", {}) for c in CORNERS}


def _plant_parameters(plant: dict, sources: dict) -> dict:
    """Every ``VehicleRidePlant`` parameter, its value and source (``default``, or that of
    ``sources``: ``--set``, ``--from FILE``)."""
    record = {v.name: {"value": v.start, "source": "default"}
              for v in VehicleRidePlant.VARIABLES if v.causality == "parameter"}
    record.update({n: {"value": v, "source": sources[n]} for n, v in plant.items()})
    return record


def _road_record(values: dict, road) -> dict:
    """The road's provenance: the quarter car's record and the four wheels' placement."""
    front = road.corners["fl"]
    record = {"spec": values["road"], "name": road.name,
              "label": getattr(front, "label", road.name), "seed": values["seed"],
              "speed": values["speed"], "lateral_offset": values["lateral_offset"],
              "rear_delay_s": road.delay, "tracks": road.tracks,
              "lateral_positions": dict(road.lateral)}
    return record | road_file_record(values["road"])


def cmd_run_vehicle(args) -> int:
    """Run the full vehicle from the options of ``cosim run`` (see the module docstring)."""
    problems = []
    try:
        recorded, controller, plant = _recorded(args.from_file)
    except ConfigurationError as exc:
        (recorded, controller, plant), problems = ({}, {}, {}), [str(exc)]
    values, sources = resolve_options(args, recorded)
    values, sources = {"vehicle": "full", **values}, {"vehicle": "option", **sources}
    try:
        default_stop_time(values, sources)  # a sampled road: as long as the road lasts
    except ConfigurationError as exc:
        problems.append(str(exc))
        values["stop_time"] = values["stop_time"] or defaults.STOP_TIME
    try:
        settings = parse_settings(args.set)
    except ConfigurationError as exc:
        settings = {}
        problems.append(str(exc))
    setting_sources = {"controller": dict.fromkeys(controller, f"--from {args.from_file}"),
                       "plant": dict.fromkeys(plant, f"--from {args.from_file}")}
    for name, value in settings.items():
        group, target = ("plant", plant) if name.startswith("plant.") else \
            ("controller", controller)
        target[name.removeprefix("plant.")] = value
        setting_sources[group][name.removeprefix("plant.")] = "--set"
    problems += RunPoint(controller=values["controller"], delay=values["delay"],
                         parameters=tuple(controller.items())).controller_problems()
    grid = {k: values[k] for k in ("speed", "stop_time", "step", "seed", "lateral_offset")}
    grid["past_end"] = values["road_past_end"]
    try:  # the road, the time grid and the plant's parameters, before any FMU is built
        experiment = vehicle_experiment(values["road"], plant, **grid)
    except ConfigurationError as exc:
        experiment = None
        problems.append(str(exc))
    problems += output_problems(values["format"])
    out = Path(args.out)
    try:
        check_writable(out)
    except ConfigurationError as exc:
        problems.append(str(exc))
    if problems:
        raise SettingsError(list(dict.fromkeys(problems)), "The vehicle run's settings")
    started, wall = datetime.now(UTC), time.perf_counter()
    model = fmu_of(values["controller"])
    fmus = {VEHICLE_FMU: vehicle_fmu(args.fmu_dir, out, args.fmus, args.fmi)}
    if model:
        fmus.update(fmu_paths(args.fmu_dir, out, (model,), args.fmus, args.fmi))
    out.mkdir(parents=True, exist_ok=True)
    parameters = {"controller": _corner_parameters(values, controller,
                                                   setting_sources["controller"]),
                  "plant": _plant_parameters(plant, setting_sources["plant"])}
    record = run_record(values, sources, parameters,
                        fmus, _road_record(values, experiment.road), started)
    envelope = None

    def accumulators(columns):
        nonlocal envelope
        envelope = vehicle_envelope(columns, experiment.n_steps + 1, values["step"])
        return [envelope]

    if values["plot"]:
        warm_up_plotting()
    bar, progress = progress_bar(args, values["stop_time"])
    try:
        result = run_vehicle(
            fmus, values["road"], controller=values["controller"], delay=values["delay"],
            parameters=controller or None, plant_parameters=plant, **grid,
            record_weights=bool(values["record_weights"]), keep_in_memory=False,
            outputs=lambda c, u, d: open_outputs(out, values["format"], c, u, d,
                                                 json_ready(record)),
            accumulators=accumulators if values["plot"] else None, progress=progress)
    finally:
        bar.close()
    record["provenance"]["wall_time_s"] = time.perf_counter() - wall
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(json_ready({**result.metrics, **record}), indent=2,
                                       allow_nan=False) + "\n")
    written = [out / FILE_NAMES[f] for f in dict.fromkeys(values["format"])] + [metrics_path]
    if values["plot"] and envelope is not None:
        written.append(plot_vehicle_run(
            envelope, out / "run.png", units=result.units, title=_headline(values, experiment),
            note=partial_note(result, values["stop_time"])))
    if not args.quiet:
        _summary(values, experiment, result, written)
    if not result.success:
        if result.message.startswith("interrupted"):
            return EXIT_INTERRUPTED
        print(f"error: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _headline(values: dict, experiment) -> str:
    label = getattr(experiment.road.corners["fl"], "label", experiment.road.name)
    return (f"full vehicle, {values['controller']} at each corner on {label}, tau = "
            f"{values['delay'] * 1e3:g} ms, h = {values['step']:g} s")


def _summary(values, experiment, result, written) -> None:
    print(f"{_headline(values, experiment)}, {values['stop_time']:g} s: {result.message}")
    body = result.metrics["body"]
    print(f"  body (ISO 2631-1)  a_w,z {body['heave_acceleration_wk_rms']:.4g} m/s2, "
          f"a_w pitch {body['pitch_acceleration_we_rms']:.4g} rad/s2, "
          f"a_w roll {body['roll_acceleration_we_rms']:.4g} rad/s2, "
          f"a_v {body['vibration_total_value']:.4g} m/s2")
    print(f"  body               heave peak {body['heave_peak']:.4g} m, pitch peak "
          f"{body['pitch_peak']:.4g} rad, roll peak {body['roll_peak']:.4g} rad")
    for corner, m in result.metrics["corners"].items():
        print(f"  {corner}: stroke peak {m['suspension_stroke_peak']:.4g} m (PR3 "
              f"{'ok' if m['pr3_satisfied'] else 'violated'}), tire-load ratio peak "
              f"{m['tire_load_ratio_peak']:.4g} (PR2 "
              f"{'ok' if m['pr2_satisfied'] else 'violated'}), force rms "
              f"{m['actuator_force_rms']:.4g} N")
    if result.diverged:
        print(f"  DIVERGED at t = {result.diverged_time:.6g} s")
    print(f"wrote {', '.join(str(p) for p in written)}")

