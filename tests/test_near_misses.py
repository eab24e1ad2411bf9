"""benchmarks/harvest_near_misses.py: the per-layout counts of nudged trials."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from harvest_near_misses import any_nudge, summarise_nudges  # noqa: E402


def test_summarise_nudges_counts_per_failed_layout():
    """Two failed layouts of 10, three trials each: layout A harvested once and collided
    twice, layout B collided once and timed out twice."""
    trials = {"success": np.array([0, 1, 0, 0, 0, 0]), "collision": np.array([1, 0, 1, 0, 1, 0])}
    summary = summarise_nudges(trials, np.array([2, 7]), 3, 10)
    assert summary["trials_harvested"] == [1, 0] and summary["trials_collided"] == [2, 1]
    assert summary["near_misses"] == 1
    assert summary["best_of_trials_success_rate"] == 0.9
    assert summary["nudged_success_rate_on_failed"] == 1 / 6


def test_any_nudge_counts_a_layout_once_whatever_std_harvested_it():
    """Three failed layouts of 20: the first harvested by both stds, the second by the
    second only, the third by neither."""
    passes = {"0.1": {"trials_harvested": [2, 0, 0]}, "0.5": {"trials_harvested": [1, 3, 0]}}
    assert any_nudge(passes, 20) == {"near_misses_any_std": 2, "best_of_all_trials_success_rate": 19 / 20}
