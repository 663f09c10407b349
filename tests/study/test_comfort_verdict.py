"""The comfort verdict, from made-up run tables: a controller beats passive when its a_w is
lower seed by seed (a one-sided paired t-test, p < 0.05, and by more than 1 %), never with
one seed, and never where one of its runs diverged."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from cosim.study.comfort import COLUMNS, ComfortSettings, markdown, run_key, summarise, verdicts
from cosim.study.paired import ALPHA, ONE_SEED, paired_comparison

SEEDS = (0, 1, 2)
PASSIVE = {0: 0.5, 1: 1.0, 2: 1.5}  # the seeds' roads differ a lot: a large spread


def _one_sided_p(controller, passive):
    """The paired t-test written out: t = mean(d) / (sd(d) / sqrt(n)), n - 1 dof."""
    d = np.array([controller[s] - passive[s] for s in passive])
    t = d.mean() / (d.std(ddof=1) / math.sqrt(d.size))
    return stats.t.cdf(t, d.size - 1)


def test_every_seed_lower_beats_passive_even_when_the_seeds_spread_more_than_the_gain():
    controller = {0: 0.48, 1: 0.96, 2: 1.44}  # 4 % below passive on every road
    result = paired_comparison(controller, PASSIVE)
    assert result.seeds == 3 and result.better and result.judged
    assert result.p_value == pytest.approx(_one_sided_p(controller, PASSIVE), rel=1e-9)
    assert result.p_value < ALPHA
    assert result.relative_difference == pytest.approx(-0.04)
    assert result.text().startswith("-4.0 %, p = ")


def test_lower_on_average_but_not_seed_by_seed_is_not_better():
    controller = {0: 0.30, 1: 1.20, 2: 1.35}  # mean 0.95 < 1.0, but one road worse
    result = paired_comparison(controller, PASSIVE)
    assert result.judged and not result.better
    assert result.p_value == pytest.approx(_one_sided_p(controller, PASSIVE), rel=1e-9)
    assert result.p_value > ALPHA


def test_lower_on_every_seed_by_less_than_one_percent_is_no_difference():
    controller = {s: v * 0.995 for s, v in PASSIVE.items()}
    result = paired_comparison(controller, PASSIVE)
    assert result.p_value < ALPHA and not result.better


def test_the_same_difference_on_every_seed_has_no_spread_and_p_0_or_1():
    lower = paired_comparison({s: v - 0.1 for s, v in PASSIVE.items()}, PASSIVE)
    higher = paired_comparison({s: v + 0.1 for s, v in PASSIVE.items()}, PASSIVE)
    same = paired_comparison(dict(PASSIVE), PASSIVE)
    assert (lower.p_value, lower.better) == (0.0, True)
    assert (higher.p_value, higher.better) == (1.0, False)
    assert (same.p_value, same.better) == (1.0, False)


def test_one_seed_gives_no_verdict_and_says_so():
    result = paired_comparison({0: 0.1}, {0: 1.0})
    assert not result.judged and not result.better and math.isnan(result.p_value)
    assert result.reason == ONE_SEED == "one seed: no spread, no verdict on significance"
    assert result.text() == f"n/a ({ONE_SEED})"


def test_a_diverged_run_prevents_better_and_the_pairs_are_the_seeds_both_ran():
    result = paired_comparison({0: 0.45, 2: 1.35}, PASSIVE, failed=1)
    assert result.seeds == 2 and result.judged and not result.better
    assert "1 run(s) diverged or failed" in result.reason


# -- the study's verdicts and report from a made-up run table ------------------------------

def _outcomes(table: dict[str, dict[int, float | None]], settings) -> dict:
    """Run outcomes of every controller and seed; a_w None: the run diverged."""
    out = {}
    for name, by_seed in table.items():
        for seed, aw in by_seed.items():
            metrics = {k: 1.0 for k, _ in COLUMNS}
            metrics.update(suspension_stroke_peak=0.05, tire_load_ratio_peak=0.5,
                           body_acceleration_wk_rms=math.nan if aw is None else aw,
                           success=True, diverged=aw is None)
            out[run_key(name, "C", 20.0, seed)] = SimpleNamespace(metrics=metrics)
    for name in settings.controllers:
        assert all(run_key(name, "C", 20.0, s) in out for s in settings.seeds), name
    return out


def _study(table, seeds=SEEDS):
    settings = ComfortSettings(classes=("C",), speeds=(20.0,), seeds=seeds)
    cells = summarise(_outcomes(table, settings), settings)
    return settings, cells, {v["controller"]: v for v in verdicts(cells, settings)}


def test_the_studys_verdicts_pair_the_seeds():
    settings, cells, found = _study({
        "passive": PASSIVE,
        "skyhook": {0: 0.48, 1: 0.96, 2: 1.44},  # every road 4 % lower
        "hybrid": {0: 0.30, 1: 1.20, 2: 1.35},  # lower mean, one road worse
        "lqr": {0: 0.40, 1: None, 2: 1.20},  # much lower, but a run diverged
        "lqr-nopredict": {0: 0.6, 1: 1.1, 2: 1.6},
        "ft": {0: 1.5, 1: 3.0, 2: 4.5}})
    assert found["skyhook"]["beats_passive"] == ["C@20"]
    assert found["hybrid"]["beats_passive"] == []
    assert found["lqr"]["beats_passive"] == [] and found["lqr"]["runs_diverged"] == 1
    assert found["lqr-nopredict"]["beats_passive"] == [] and found["ft"]["beats_passive"] == []
    p = _one_sided_p({0: 0.48, 1: 0.96, 2: 1.44}, PASSIVE)
    assert found["skyhook"]["paired"]["C@20"]["p_value"] == pytest.approx(p, rel=1e-9)
    assert f"in 1 of 1 conditions (C@20 p = {p:.2g})" in found["skyhook"]["statement"]
    lines = markdown(cells, list(found.values()), settings, "f.png", 18, 1.0)
    text = "\n".join(lines)
    assert "one-sided paired t-test" in text and f"p < {ALPHA:g}" in text
    skyhook = next(line for line in lines if "| skyhook |" in line)
    assert skyhook.endswith(f"| 3/3 | -4.0 %, p = {p:.2g} |")
    assert "± n/a" not in text


def test_with_one_seed_the_study_reports_no_spread_and_no_verdict():
    table = {name: {0: aw} for name, aw in (("passive", 1.0), ("skyhook", 0.8), ("hybrid", 0.9),
                                            ("lqr", 0.7), ("lqr-nopredict", 1.1), ("ft", 3.0))}
    settings, cells, found = _study(table, seeds=(0,))
    assert all(v["beats_passive"] == [] for k, v in found.items() if k != "passive")
    assert found["skyhook"]["statement"].startswith(f"skyhook: {ONE_SEED}; a_w / passive")
    assert "spread" not in found["skyhook"]["statement"].replace(ONE_SEED, "")
    lines = markdown(cells, list(found.values()), settings, "f.png", 6, 1.0)
    rows = [line for line in lines if line.startswith("| C | 20 |")]
    assert len(rows) == 6 and all("± 0 " not in r and "± n/a" in r for r in rows)
    assert all(r.endswith(f"| n/a ({ONE_SEED}) |") for r in rows if "| passive |" not in r)
