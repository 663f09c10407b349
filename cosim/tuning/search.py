"""The search of ``cosim tune``: Optuna's NSGA-II with constraints, evaluated on Dask.

Determinism. A batch of ``batch`` trials is asked from the sampler (seeded with
``seed``), all their runs go to the cluster at once, and the trials are told in trial
order once every run of the batch is back. The sampler sees the same sequence of asks and
tells whatever the number of workers and the order the runs finish in, and every run is
deterministic (same settings, bitwise the same metrics), so the trials are a function of
the setup alone. The batch is the NSGA-II population: each batch is one generation, bred
from the previous ones.

References. The same scenario is run, with the same constraints, for passive, the tuned
controller with its defaults (untuned), and the baselines skyhook and lqr with theirs.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import optuna
from tqdm import tqdm

from cosim.engine.point import point_fmus
from cosim.errors import ConfigurationError, SettingsError
from cosim.sweep.cluster import DaskRunner
from cosim.sweep.execute import execute_run
from cosim.sweep.spec import SweepRun
from cosim.tuning.evaluate import DELAY_FACTORS, Evaluation, Limits, Scenario, evaluate
from cosim.tuning.space import (
    DEFAULT_OBJECTIVES,
    SEARCH_SPACES,
    TUNABLE,
    Gain,
    objective_problems,
    search_space,
)

__all__ = ["REFERENCES", "Trial", "TuningResult", "TuningSetup", "pareto_front", "tune"]

logger = logging.getLogger(__name__)

#: The references run beside every tuning (with their defaults), besides the untuned one.
REFERENCES = ("passive", "skyhook", "lqr")
#: Default number of trials and trials per batch (the NSGA-II population).
DEFAULT_TRIALS = 200
DEFAULT_BATCH = 20


@dataclass(frozen=True)
class TuningSetup:
    """What to tune, for what, on which runs."""

    controller: str = "ft"
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    trials: int = DEFAULT_TRIALS
    batch: int = DEFAULT_BATCH
    seed: int = 0
    """Seed of the sampler."""
    scenario: Scenario = Scenario()
    limits: Limits = Limits()
    command: str = ""
    """The command that started the tuning (recorded in the outputs)."""

    @property
    def space(self) -> tuple[Gain, ...]:
        return search_space(self.controller, dict(self.scenario.controller_settings))

    def problems(self) -> list[str]:
        """Every problem of the setup, found without building or loading an FMU: the
        controller, the objectives, the counts, and every run a trial can make (the
        scenario and the fixed settings with the gains at their defaults and at both ends
        of their ranges)."""
        if self.controller not in TUNABLE:
            return [f"The controllers that can be tuned are {', '.join(TUNABLE)}; got "
                    f"{self.controller!r}."]
        problems = objective_problems(list(self.objectives))
        if self.trials < 1:
            problems.append(f"The number of trials must be >= 1, got {self.trials}.")
        if self.batch < 2:
            problems.append(f"The batch (NSGA-II population) must be >= 2, got {self.batch}.")
        if not self.space:
            problems.append(f"Every gain of {self.controller} "
                            f"({', '.join(g.name for g in SEARCH_SPACES[self.controller])}) "
                            f"is fixed by a setting: nothing to search.")
        for name, value in (("force limit", self.limits.force),
                            ("tire-load ratio limit", self.limits.tire_load_ratio),
                            ("stroke limit", self.limits.stroke)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                problems.append(f"The {name} must be a finite number > 0, got {value!r}.")
        for end in ("default", "low", "high"):
            gains = {g.name: getattr(g, end) for g in self.space}
            for point in self.scenario.points(self.controller, gains):
                problems += point.problems()
        return list(dict.fromkeys(problems))

    def check(self) -> None:
        problems = self.problems()
        if problems:
            raise SettingsError(problems, "The tuning's settings")


@dataclass
class Trial:
    """One setting of the gains and what it gave."""

    number: int
    gains: dict
    evaluation: Evaluation


@dataclass
class TuningResult:
    setup: TuningSetup
    trials: list[Trial]
    references: dict[str, Evaluation]
    """Label -> evaluation: ``passive``, ``<controller> (untuned)``, ``skyhook``, ``lqr``."""
    n_runs: int = 0
    """Runs made (references included)."""
    wall_s: float = 0.0
    """Wall time from entering the cluster to the last tell [s]."""
    run_s: float = 0.0
    """Wall time spent waiting for batches of runs [s]."""
    busy_s: float = 0.0
    """Sum of the runs' own wall times on their workers [s] (busy / (run_s * workers) is
    how busy the workers were)."""
    n_workers: int = 0
    interrupted: bool = False
    reference_gains: dict[str, dict] = field(default_factory=dict)

    @property
    def feasible(self) -> list[Trial]:
        return [t for t in self.trials if t.evaluation.feasible]

    def objectives(self, trial: Trial) -> tuple[float, ...]:
        return tuple(trial.evaluation.value(name) for name in self.setup.objectives)

    def pareto(self) -> list[Trial]:
        """The feasible trials no other feasible trial dominates, in trial order."""
        return pareto_front(self.feasible, self.objectives)


def pareto_front(trials: list, values) -> list:
    """The members of ``trials`` whose ``values(trial)`` (to minimise) no other member
    dominates (no worse in every value and better in one); a trial with a non-finite
    value is left out."""
    points = [(t, values(t)) for t in trials]
    points = [(t, v) for t, v in points if all(math.isfinite(x) for x in v)]

    def dominates(a, b):
        return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))

    return [t for t, v in points if not any(dominates(w, v) for _, w in points)]


def _untuned_label(controller: str) -> str:
    return f"{controller} (untuned)"


def _references(setup: TuningSetup) -> dict[str, tuple[str, dict, bool]]:
    """Label -> (controller, gains, with the fixed settings) of the reference runs."""
    untuned = {g.name: g.default for g in setup.space}
    refs = {"passive": ("passive", {}, False),
            _untuned_label(setup.controller): (setup.controller, untuned, True)}
    refs.update({name: (name, {}, False) for name in REFERENCES
                 if name not in refs and name != setup.controller})
    return refs


def _runs(setup: TuningSetup, settings: list[tuple[str, dict, bool]], first: int) -> list:
    """The :class:`SweepRun` s of ``settings``, three per setting (``DELAY_FACTORS``)."""
    runs = []
    for controller, gains, fixed in settings:
        for point in setup.scenario.points(controller, gains, fixed):
            runs.append(SweepRun(first + len(runs), point))
    return runs


def _group(records: list, n: int = len(DELAY_FACTORS)) -> list[list]:
    return [records[i:i + n] for i in range(0, len(records), n)]


def tune(setup: TuningSetup, fmus: dict, *, scheduler: str | None = None,
         workers: int | None = None, progress: bool = False,
         worker_log_level: int | None = None) -> TuningResult:
    """Run the search of ``setup`` (checked first) on Dask and return every trial.

    ``fmus`` maps model identifiers to FMU paths (the plant, the paper's controller and
    the baseline controller); a local cluster of ``workers`` one-thread processes is
    started unless ``scheduler`` names one. Ctrl-C ends the search after the batches told
    so far (``interrupted``).
    """
    setup.check()
    space = setup.space
    distributions = {g.name: optuna.distributions.FloatDistribution(g.low, g.high, log=True)
                     for g in space}
    sampler = optuna.samplers.NSGAIISampler(population_size=setup.batch, seed=setup.seed)
    study = optuna.create_study(directions=["minimize"] * len(setup.objectives),
                                sampler=sampler)
    references = _references(setup)
    required = tuple(dict.fromkeys(m for c, _, _ in references.values() for m in point_fmus(c)))
    missing = [m for m in required if m not in fmus]
    if missing:
        raise ConfigurationError(f"The tuning needs the FMU(s) {', '.join(missing)}.")
    started = time.perf_counter()
    result = TuningResult(setup, [], {}, reference_gains={k: v[1] for k, v in
                                                          references.items()})
    bar = tqdm(total=setup.trials, desc="tune", unit="trial", disable=not progress)
    try:
        with DaskRunner(fmus, required, scheduler=scheduler, workers=workers,
                        worker_log_level=worker_log_level) as runner:
            result.n_workers = runner.n_workers
            runs = _runs(setup, list(references.values()), 0)
            records, interrupted, run_s = runner.map(execute_run, runs)
            _count(result, records, run_s)
            result.references = {label: evaluate(group, setup.limits) for label, group in
                                 zip(references, _group(records))}
            try:
                interrupted = interrupted or _search(setup, study, distributions, runner, result,
                                                     bar)
            except KeyboardInterrupt:  # between two batches: the trials told are kept
                runner.stop()
                interrupted = True
            result.interrupted = interrupted
    finally:
        bar.close()
    result.wall_s = time.perf_counter() - started
    return result


def _search(setup: TuningSetup, study, distributions, runner, result: TuningResult,
            bar) -> bool:
    """Ask, run and tell batches of trials until there are ``setup.trials``; True if Ctrl-C
    stopped a batch (its trials are not told)."""
    while len(result.trials) < setup.trials:
        n = min(setup.batch, setup.trials - len(result.trials))
        asked = [study.ask(distributions) for _ in range(n)]
        settings = [(setup.controller, dict(t.params), True) for t in asked]
        runs = _runs(setup, settings, result.n_runs)
        records, interrupted, run_s = runner.map(execute_run, runs)
        _count(result, records, run_s)
        if interrupted:
            return True
        for trial, (_, gains, _), group in zip(asked, settings, _group(records)):
            evaluation = evaluate(group, setup.limits)
            _tell(study, trial, evaluation, setup.objectives)
            result.trials.append(Trial(trial.number, gains, evaluation))
        bar.update(n)
        bar.set_postfix(feasible=len(result.feasible))
    return False


def _count(result: TuningResult, records: list, run_s: float) -> None:
    """Add a batch's runs and times to ``result``."""
    result.n_runs += sum(1 for r in records if r is not None)
    result.run_s += run_s
    result.busy_s += sum(r["elapsed_s"] for r in records
                         if r is not None and math.isfinite(r["elapsed_s"]))


def _tell(study, trial, evaluation: Evaluation, objectives) -> None:
    """Tell Optuna a trial: its constraints, and its objectives (a trial without a finite
    value of every objective -- a run that raised -- is told as failed)."""
    values = [evaluation.value(name) for name in objectives]
    if not all(math.isfinite(v) for v in values):
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return
    for name, value in evaluation.violations.items():
        trial.set_constraint(name, value)
    study.tell(trial, values)
