"""``report.md``: what a tuning found, as statements computed from its trials.

The questions (issue 15, part 4): can the controller structure beat passive comfort
(a_w below passive) while keeping a displacement advantage (x1 RMS below passive), and how
does it then compare with the baselines skyhook and LQR (their defaults, run on the same
scenario as references)? Every number is computed here from the runs; the same
statements hold for any objectives, since a_w and the x1 RMS of every trial are recorded.
"""

from __future__ import annotations

import math
from pathlib import Path

from cosim.tuning.evaluate import CONSTRAINT_COLUMNS, Evaluation
from cosim.tuning.outputs import reported_metrics, ssv_name
from cosim.tuning.search import REFERENCES, Trial, TuningResult, pareto_front
from fmu_controller.parameters import ControllerParameters

__all__ = ["best_comfort", "write_report"]

AW, X1 = "body_acceleration_wk_rms", "body_displacement_rms"
_FT_DEFAULTS = {k: getattr(ControllerParameters(), k) for k in ("m_s_nominal", "k_s", "K",
                                                                "Lambda")}
#: Rows of the Pareto table in the report (the whole front is in pareto.csv).
PARETO_ROWS = 25


def _aw(ev: Evaluation) -> str:
    return f"{ev.value(AW):.4f} m/s²"


def _x1(ev: Evaluation) -> str:
    return f"{ev.value(X1) * 1e3:.2f} mm"


def _change(value: float, reference: float) -> str:
    if not (math.isfinite(value) and math.isfinite(reference) and reference != 0):
        return "n/a"
    return f"{(value / reference - 1) * 100:+.1f} %"


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def best_comfort(trials: list[Trial]) -> Trial | None:
    """The trial of lowest a_w (the first of equals), None if there is none."""
    finite = [t for t in trials if math.isfinite(t.evaluation.value(AW))]
    return min(finite, key=lambda t: t.evaluation.value(AW)) if finite else None


def _dominates(a: Evaluation, b: Evaluation) -> bool:
    """a at least as good as b in a_w and x1 RMS, and better in one."""
    pa, pb = (a.value(AW), a.value(X1)), (b.value(AW), b.value(X1))
    return all(x <= y for x, y in zip(pa, pb)) and any(x < y for x, y in zip(pa, pb))


def _describe(trial: Trial) -> str:
    gains = ", ".join(f"{k} = {v:.4g}" for k, v in trial.gains.items())
    return f"trial {trial.number} ({gains})"


def _answer_passive(result: TuningResult, passive: Evaluation) -> list[str]:
    name = result.setup.controller
    feasible = result.feasible
    both = [t for t in feasible if t.evaluation.value(AW) < passive.value(AW)
            and t.evaluation.value(X1) < passive.value(X1)]
    lines = [f"Passive on this scenario: a_w {_aw(passive)}, x1 RMS {_x1(passive)}."]
    if both:
        best = best_comfort(both)
        front = pareto_front(both, lambda t: (t.evaluation.value(AW), t.evaluation.value(X1)))
        lines.append(
            f"**Yes.** {len(both)} of the {len(feasible)} feasible trials of {name} have both "
            f"a_w and x1 RMS below passive ({len(front)} of them non-dominated in these two). "
            f"The best comfort among them is {_describe(best)}: a_w {_aw(best.evaluation)} "
            f"({_change(best.evaluation.value(AW), passive.value(AW))} against passive), x1 "
            f"RMS {_x1(best.evaluation)} "
            f"({_change(best.evaluation.value(X1), passive.value(X1))}).")
        lowest_x1 = min(both, key=lambda t: t.evaluation.value(X1))
        lines.append(f"The lowest x1 RMS among them is trial {lowest_x1.number}: "
                     f"{_x1(lowest_x1.evaluation)} at a_w {_aw(lowest_x1.evaluation)}.")
        return lines
    lines.append(f"**No.** None of the {len(feasible)} feasible trials of {name} has both "
                 f"a_w and x1 RMS below passive.")
    for what, keep, other in (("x1 RMS below passive", X1, AW), ("a_w below passive", AW, X1)):
        group = [t for t in feasible if t.evaluation.value(keep) < passive.value(keep)]
        if group:
            best = min(group, key=lambda t: t.evaluation.value(other))
            lines.append(f"Among the {len(group)} feasible trials with {what}, the best "
                         f"{'a_w' if other == AW else 'x1 RMS'} is "
                         f"{_aw(best.evaluation) if other == AW else _x1(best.evaluation)} "
                         f"(trial {best.number}; passive "
                         f"{_aw(passive) if other == AW else _x1(passive)}).")
        else:
            lines.append(f"No feasible trial has {what}.")
    return lines


def _structure(result: TuningResult, best: Trial) -> str:
    """For the paper's controller: the sky-hook damping and sky spring its gains amount to
    (:mod:`cosim.tuning.space`: U ~ -m_s (k_s + 1)(x2 + (K + Lambda) x1 + ...))."""
    values = {**_FT_DEFAULTS, **dict(result.setup.scenario.controller_settings), **best.gains}
    m_s, k_s = float(values["m_s_nominal"]), float(values["k_s"])
    damping = m_s * (k_s + 1.0)
    spring = damping * (float(values["K"]) + float(values["Lambda"]))
    return (f"In the structure's terms (U ≈ −m_s (k_s + 1)(x2 + (K + Λ) x1 + KΛ ∫x1 "
            f"+ ∫e_u) while the FLS is nearly constant), trial {best.number} is a sky-hook "
            f"damper of "
            f"{damping:.0f} N·s/m with a sky spring of {spring:.0f} N/m; however small k_s, "
            f"the damping stays above m_s = {m_s:.0f} N·s/m, and it acts through the delay.")


def _answer_baseline(result: TuningResult, label: str, ref: Evaluation,
                     best: Trial | None) -> str:
    name = result.setup.controller
    state = ("feasible" if ref.feasible else
             f"infeasible: {', '.join(ref.violated) or ref.error}")
    text = f"- **{label}** (its defaults; {state}): a_w {_aw(ref)}, x1 RMS {_x1(ref)}. "
    dominating = [t for t in result.feasible if _dominates(t.evaluation, ref)]
    if dominating:
        text += (f"{len(dominating)} feasible trials of {name} are better in both (or equal "
                 f"in one); ")
    else:
        text += f"No feasible trial of {name} is better in both; "
    if best is not None:
        ev = best.evaluation
        text += (f"the best-comfort feasible trial {best.number} has a_w "
                 f"{_change(ev.value(AW), ref.value(AW))} and x1 RMS "
                 f"{_change(ev.value(X1), ref.value(X1))} against it.")
    if best is not None and _dominates(ref, best.evaluation):
        text += f" {label} is better than that trial in both."
    return text


def _reference_table(result: TuningResult) -> list[str]:
    metrics = reported_metrics(result)
    columns = [*metrics, *CONSTRAINT_COLUMNS]
    lines = ["| reference | " + " | ".join(columns) + " | feasible |",
             "|---" * (len(columns) + 2) + "|"]
    for label, ev in result.references.items():
        values = [ev.metrics.get(m) for m in metrics] + [ev.constraints.get(c)
                                                        for c in CONSTRAINT_COLUMNS]
        lines.append(f"| {label} | " + " | ".join(_cell(v) for v in values)
                     + f" | {_cell(ev.feasible)} |")
    return lines


def _pareto_table(result: TuningResult) -> list[str]:
    gains = [g.name for g in result.setup.space]
    metrics = reported_metrics(result)
    front = sorted(result.pareto(), key=lambda t: t.evaluation.value(result.setup.objectives[0]))
    lines = ["| trial | " + " | ".join([*gains, *metrics]) + " | parameter set |",
             "|---" * (len(gains) + len(metrics) + 2) + "|"]
    for t in front[:PARETO_ROWS]:
        values = [t.gains[g] for g in gains] + [t.evaluation.metrics.get(m) for m in metrics]
        lines.append(f"| {t.number} | " + " | ".join(_cell(v) for v in values)
                     + f" | `{ssv_name(t)}` |")
    if len(front) > PARETO_ROWS:
        lines.append(f"\n({len(front) - PARETO_ROWS} more in `pareto.csv`.)")
    return lines


def _verdicts(result: TuningResult, passive, untuned, best) -> list[str]:
    """The report's answers: against passive, the untuned controller and the baselines."""
    setup, scenario = result.setup, result.setup.scenario
    name = setup.controller
    lines = [
        "## Can it beat passive comfort and keep its displacement advantage?", "",
        *[line for statement in _answer_passive(result, passive) for line in (statement, "")],
        f"Untuned ({name} with its defaults): a_w {_aw(untuned)}, x1 RMS {_x1(untuned)}, "
        + ("feasible." if untuned.feasible else
           f"infeasible ({', '.join(untuned.violated) or untuned.error})."), "",
    ]
    if best is not None:
        where = (f"parameter set `{ssv_name(best)}`" if best in result.pareto() else
                 "not on the front of the objectives")
        lines += [f"Best comfort of all feasible trials: {_describe(best)}, a_w "
                  f"{_aw(best.evaluation)}, x1 RMS {_x1(best.evaluation)} ({where}); its "
                  f"run: `{scenario.run_command(name, best.gains)}`.", ""]
        if name == "ft":
            lines += [_structure(result, best), ""]
    baselines = [r for r in REFERENCES if r != "passive" and r != name and r in result.references]
    if baselines:
        lines += ["## Against the baselines", ""]
        lines += [_answer_baseline(result, r, result.references[r], best) for r in baselines]
        lines.append("")
    return lines


def report_text(result: TuningResult) -> str:
    setup, scenario = result.setup, result.setup.scenario
    name = setup.controller
    passive = result.references["passive"]
    untuned = result.references[f"{name} (untuned)"]
    best = best_comfort(result.feasible)
    infeasible = len(result.trials) - len(result.feasible)
    reasons: dict[str, int] = {}
    for t in result.trials:
        for v in t.evaluation.violated + (["error"] if t.evaluation.error else []):
            reasons[v] = reasons.get(v, 0) + 1
    lines = [
        f"# Tuning of {name}", "",
        f"`{setup.command or 'cosim tune'}`", "",
        f"Scenario: road {scenario.road} (seed {scenario.road_seed}) at {scenario.speed:g} "
        f"m/s, {scenario.stop_time:g} s from rest, step {scenario.step:g} s, nominal delay "
        f"τ = {scenario.delay * 1e3:g} ms; each trial also run at 0.75 τ and 1.25 τ with the "
        f"controller's nominal delay held at τ. Objectives (minimised): "
        f"{', '.join(setup.objectives)}. Constraints: PR2 tire-load ratio peak < "
        f"{setup.limits.tire_load_ratio:g}, PR3 stroke peak < {setup.limits.stroke:g} m, "
        f"|U| peak ≤ {setup.limits.force:g} N, stable at each of the three delays.", "",
        f"Search: NSGA-II (Optuna), sampler seed {setup.seed}, {len(result.trials)} trials in "
        f"batches of {setup.batch}"
        + (" (interrupted)" if result.interrupted else "") + f"; {len(result.feasible)} "
        f"feasible, {infeasible} infeasible"
        + (f" ({', '.join(f'{k} {v}' for k, v in sorted(reasons.items()))})" if reasons else "")
        + f"; Pareto front of {len(result.pareto())}. {result.n_runs} runs on "
        f"{result.n_workers} worker(s) in {result.wall_s:.0f} s.", "",
    ]
    if result.interrupted:  # a search cut short answers nothing
        lines += [f"**Interrupted** (Ctrl-C) after {len(result.trials)} of {setup.trials} "
                  f"trials and {result.n_runs} runs: no verdict is drawn. The tables below "
                  f"hold what was computed (a reference not run is n/a).", ""]
    else:
        lines += _verdicts(result, passive, untuned, best)
    lines += ["## References on the same scenario", "", *_reference_table(result), "",
              "## Pareto front (feasible trials)", "", *_pareto_table(result), ""]
    return "\n".join(lines)


def write_report(result: TuningResult, path: str | Path) -> Path:
    """Write ``report.md`` (module docstring)."""
    path = Path(path)
    path.write_text(report_text(result))
    return path
