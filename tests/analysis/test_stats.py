"""The report's statistics against hand-computed values, on a hand-made results table."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rtneat.analysis import stats
from rtneat.analysis.report import choose_baseline, compare, group_runs, write_report
from rtneat.experiments.registry import load_experiment
from rtneat.sweeps.results import RESULTS_FILE, ResultsDB


def test_wilson_interval_matches_hand_computed_values() -> None:
    # z = 1.959964, by hand at 30 digits: 7/10 -> centre 0.6444934, half-width 0.2477153
    assert stats.wilson_interval(7, 10) == pytest.approx((0.3967781, 0.8922087), abs=1e-7)
    # 0/10: centre = half-width = (z²/20) / (1 + z²/10) = 0.1387664
    assert stats.wilson_interval(0, 10) == pytest.approx((0.0, 0.2775328), abs=1e-7)
    assert stats.wilson_interval(10, 10) == pytest.approx((0.7224672, 1.0), abs=1e-7)
    with pytest.raises(ValueError):
        stats.wilson_interval(3, 0)


def test_holm_adjusts_step_down_and_keeps_the_input_order() -> None:
    # sorted 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, max(0.06, 0.04·1) = 0.06
    assert stats.holm_adjust([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert stats.holm_adjust([0.5, 0.6]) == [1.0, 1.0]  # capped at 1
    assert stats.holm_adjust([0.2]) == [0.2]
    assert stats.holm_adjust([]) == []


def test_unsolved_runs_count_at_the_budget() -> None:
    got = stats.reproductions_to_solve([True, False, True, False], [100, 300, 50, 120], 300)
    assert got.tolist() == [100, 300, 50, 300]


def test_mann_whitney_two_sided_exact_for_small_samples() -> None:
    u, p = stats.mann_whitney([1, 2, 3], [4, 5, 6])
    assert u == 0.0 and p == pytest.approx(2 / 20)  # 2 of the C(6,3) = 20 orderings as extreme


def test_bootstrap_median_interval_is_deterministic_and_brackets_the_median() -> None:
    values = [120, 300, 80, 500, 500, 240, 60, 500]
    low, high = stats.bootstrap_median_ci(values, seed=7)
    assert (low, high) == stats.bootstrap_median_ci(values, seed=7)
    assert low <= np.median(values) <= high
    assert stats.bootstrap_median_ci([5, 5, 5], seed=1) == (5.0, 5.0)
    assert all(math.isnan(v) for v in stats.bootstrap_median_ci([5], seed=1))


def test_carried_forward_takes_the_last_row_at_or_before_each_point() -> None:
    rows = [{"reproduction": r, "best_fitness": f} for r, f in [(0, 0.1), (0, 0.2), (10, 0.5)]]
    got = stats.carried_forward(rows, np.array([0, 5, 10, 30]), "best_fitness")
    assert got.tolist() == [0.2, 0.2, 0.5, 0.5]


def metrics_row(reproduction: int, best: float) -> dict:
    return {
        "reproduction": reproduction,
        "best_fitness": best,
        "mean_fitness": best / 2,
        "species": 5,
        "threshold": 1.0,
        "best_nodes": 5,
        "best_connections": 4,
    }


# (experiment, [(solved, reproductions, final best fitness)]); budget 1000 for all.
TABLE = {
    "xor3": [(True, 900, 0.99), (False, 1000, 0.90), (False, 1000, 0.91), (False, 1000, 0.92)],
    "fast": [(True, 100, 0.98), (True, 200, 0.99), (True, 300, 0.985), (False, 1000, 0.95)],
    "slow": [(True, 700, 0.98), (False, 1000, 0.80), (False, 1000, 0.85)],
}


def hand_made_results(path: Path) -> None:
    config = load_experiment("xor3", ["run.reproductions=1000"]).to_dict()
    with ResultsDB(path) as db:
        for name, runs in TABLE.items():
            for seed, (solved, reps, best) in enumerate(runs, start=1):
                summary = {"solved": solved, "reproductions": reps, "best_fitness": best}
                summary["wall_s"] = 1.0
                metrics = [metrics_row(0, 0.5), metrics_row(reps, best)]
                db.record((name, seed, "h-" + name), config, summary, metrics, "test")


def test_report_statistics_on_a_hand_made_table(tmp_path: Path) -> None:
    hand_made_results(tmp_path / RESULTS_FILE)
    with ResultsDB(tmp_path / RESULTS_FILE) as db:
        groups = group_runs(db.runs())
    assert [g.label for g in groups] == ["fast", "slow", "xor3"]
    assert choose_baseline([g.label for g in groups], None) == "xor3"
    rows = {s.label: s for s in compare(groups, "xor3")}

    assert rows["fast"].solved == 3 and rows["fast"].success_ci == stats.wilson_interval(3, 4)
    # medians with unsolved at budget 1000: fast [100, 200, 300, 1000] -> 250,
    # slow [700, 1000, 1000] -> 1000, xor3 [900, 1000, 1000, 1000] -> 1000
    assert rows["fast"].median_to_solve == 250
    assert rows["slow"].median_to_solve == 1000
    assert rows["xor3"].median_to_solve == 1000
    assert rows["fast"].median_final_fitness == pytest.approx(0.9825)  # (0.98 + 0.985) / 2
    assert rows["xor3"].u is None and rows["xor3"].p_holm is None

    # Mann–Whitney vs xor3, then Holm over the two comparisons, by hand.
    _, p_fast = stats.mann_whitney([100, 200, 300, 1000], [900, 1000, 1000, 1000])
    _, p_slow = stats.mann_whitney([700, 1000, 1000], [900, 1000, 1000, 1000])
    assert rows["fast"].p == pytest.approx(p_fast) and rows["slow"].p == pytest.approx(p_slow)
    low, high = sorted([p_fast, p_slow])
    holm = {low: min(1, 2 * low), high: max(min(1, 2 * low), min(1, high))}
    assert rows["fast"].p_holm == pytest.approx(holm[p_fast])
    assert rows["slow"].p_holm == pytest.approx(holm[p_slow])


def test_report_file_names_the_baseline_and_says_unsolved_count_at_budget(tmp_path: Path) -> None:
    hand_made_results(tmp_path / RESULTS_FILE)
    text = write_report(tmp_path, baseline="slow").read_text()
    assert "Baseline: **slow**" in text and "slow (baseline)" in text
    assert "counted at its budget" in text
    table_lines = [line for line in text.splitlines() if line.startswith("|")]
    assert len({len(line) for line in table_lines[:5]}) == 1  # padded: reads as plain text
