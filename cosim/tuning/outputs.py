"""The files ``cosim tune`` writes into its folder.

``trials.csv``
    One row per trial, in trial order: ``trial``; every searched gain; the metrics of the
    nominal run that the tuning reports (its objectives, then a_w and the x1 RMS if they
    are not objectives); every constraint value (:data:`cosim.tuning.evaluate.
    CONSTRAINT_COLUMNS`); ``feasible``; ``violated`` (the constraints not met, by the names
    of :mod:`cosim.tuning.evaluate`); ``error`` (why a run failed). It holds no timing,
    so that the same setup gives the same file, byte for byte.
``pareto.csv``
    One row per feasible Pareto-optimal trial: ``trial``, every gain, the reported
    metrics, ``ssv`` (its parameter set file) and ``command``, the ``cosim run`` command of
    its nominal run, which reproduces the row's metrics exactly.
``pareto/trial-<n>.ssv``
    Each Pareto point's controller parameters as an SSP parameter set (the fixed settings
    and the gains; for the LQR the gain designed for the trial's weights, which are FMU
    parameters, the weights in the description). ``cosim export-ssp --parameters FILE``
    and :func:`cosim.interop.ssp.read_ssv` read it.
``tune.json``
    The setup, the search space, the limits, the references' metrics, the counts and
    the wall times.

Numbers are written in their shortest round-trip form (``repr``), booleans
``true``/``false``, an undefined value as an empty cell.
"""

from __future__ import annotations

import json
from pathlib import Path

from cosim.engine.controllers import controller_parameters, design_settings, fmu_of
from cosim.engine.parameters import check_parameters
from cosim.engine.results import json_ready
from cosim.interop.ssp import write_ssv
from cosim.sweep.table import write_csv
from cosim.tuning.evaluate import CONSTRAINT_COLUMNS, DELAY_FACTORS
from cosim.tuning.search import Trial, TuningResult
from cosim.tuning.space import DEFAULT_OBJECTIVES
from fmu_baseline.parameters import GAIN_NAMES

__all__ = ["reported_metrics", "parameter_set", "write_outputs"]

#: The folder of the Pareto points' parameter sets.
PARETO_FOLDER = "pareto"


def reported_metrics(result: TuningResult) -> list[str]:
    """The metrics the tables report: the objectives, then a_w and the x1 RMS."""
    return list(dict.fromkeys([*result.setup.objectives, *DEFAULT_OBJECTIVES]))


def parameter_set(result: TuningResult, gains: dict) -> dict:
    """The controller parameters of a trial as FMU parameters, typed as the FMU declares
    them: the fixed settings and the gains (for the LQR, the gain designed for them)."""
    setup = result.setup
    values = {**dict(setup.scenario.controller_settings), **gains}
    design = design_settings(setup.controller)
    if design:
        designed = controller_parameters(setup.controller, setup.scenario.delay, values)
        values = {k: v for k, v in values.items() if k not in design}
        values.update({k: designed[k] for k in GAIN_NAMES})
    typed, _ = check_parameters(fmu_of(setup.controller), values)
    return typed


def ssv_name(trial: Trial) -> str:
    return f"{PARETO_FOLDER}/trial-{trial.number}.ssv"


def _trial_row(result: TuningResult, trial: Trial) -> dict:
    ev = trial.evaluation
    return {"trial": trial.number, **trial.gains,
            **{m: ev.metrics.get(m) for m in reported_metrics(result)}, **ev.constraints,
            "feasible": ev.feasible, "violated": " ".join(ev.violated), "error": ev.error}


def write_trials(result: TuningResult, path: Path) -> Path:
    """``trials.csv`` (module docstring)."""
    gains = [g.name for g in result.setup.space]
    columns = ["trial", *gains, *reported_metrics(result), *CONSTRAINT_COLUMNS, "feasible",
               "violated", "error"]
    return write_csv(path, columns, [_trial_row(result, t) for t in result.trials])


def write_pareto(result: TuningResult, out: Path) -> list[Path]:
    """``pareto.csv`` and ``pareto/trial-<n>.ssv`` (module docstring)."""
    setup = result.setup
    gains = [g.name for g in setup.space]
    metrics = reported_metrics(result)
    rows, written = [], []
    for stale in (out / PARETO_FOLDER).glob("trial-*.ssv"):  # of an earlier tuning here
        stale.unlink()
    for trial in result.pareto():
        command = setup.scenario.run_command(setup.controller, trial.gains)
        rows.append({"trial": trial.number, **trial.gains,
                     **{m: trial.evaluation.metrics.get(m) for m in metrics},
                     "ssv": ssv_name(trial), "command": command})
        weights = (" for the LQR weights " + ", ".join(f"{k} = {v!r}" for k, v in
                                                       trial.gains.items())
                   if design_settings(setup.controller) else "")
        description = (f"{setup.controller}: trial {trial.number} of "
                       f"{setup.command or 'cosim tune'}{weights}; its nominal run: {command}")
        written.append(write_ssv(out / ssv_name(trial), parameter_set(result, trial.gains),
                                 f"{setup.controller}-trial-{trial.number}", description))
    columns = ["trial", *gains, *metrics, "ssv", "command"]
    return [write_csv(out / "pareto.csv", columns, rows), *written]


def summary(result: TuningResult) -> dict:
    """The contents of ``tune.json``."""
    setup = result.setup
    return {
        "command": setup.command, "controller": setup.controller,
        "objectives": list(setup.objectives), "trials": setup.trials, "batch": setup.batch,
        "seed": setup.seed, "scenario": {**{k: getattr(setup.scenario, k) for k in (
            "road", "speed", "stop_time", "road_seed", "delay", "step")},
            "controller_settings": dict(setup.scenario.controller_settings),
            "plant_settings": dict(setup.scenario.plant_settings),
            "delay_factors": list(DELAY_FACTORS)},
        "limits": vars(setup.limits),
        "space": [{"name": g.name, "low": g.low, "high": g.high, "default": g.default,
                   "unit": g.unit, "scale": "log"} for g in setup.space],
        "references": {label: {"gains": result.reference_gains.get(label, {}),
                               "metrics": ev.metrics, "constraints": ev.constraints,
                               "feasible": ev.feasible, "violated": ev.violated,
                               "error": ev.error}
                       for label, ev in result.references.items()},
        "trials_done": len(result.trials), "feasible": len(result.feasible),
        "pareto": [t.number for t in result.pareto()], "runs": result.n_runs,
        "workers": result.n_workers,
        "wall_s": result.wall_s, "run_s": result.run_s, "busy_s": result.busy_s,
        "interrupted": result.interrupted,
    }


def write_outputs(result: TuningResult, out: str | Path) -> list[Path]:
    """Write ``trials.csv``, ``pareto.csv``, the Pareto points' ``.ssv`` files and
    ``tune.json`` into ``out``; return their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = [write_trials(result, out / "trials.csv"), *write_pareto(result, out)]
    info = out / "tune.json"
    info.write_text(json.dumps(json_ready(summary(result)), indent=2) + "\n")
    return [*written, info]
