"""benchmarks/curriculum_curves.py: one curve per curriculum, its stages joined end to end."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import curriculum_curves  # noqa: E402


def evaluation(env_steps: int, success: float) -> dict:
    return {"env_steps": env_steps, "episodes": 256, "success": success, "collision": 1 - success,
            "energy_j": 30.0 * success}


def training_row(stage_a_steps: int) -> dict:
    """Stage A of ``stage_a_steps`` (one evaluation at its end), then stage B of 20 (two)."""
    return {"algo": "ppo", "stages": [
        {"env_steps": stage_a_steps, "evaluations": [evaluation(stage_a_steps, 0.5)]},
        {"env_steps": 20, "evaluations": [evaluation(10, 0.7), evaluation(20, 0.9)]}]}


def results_table() -> dict:
    score = {"success_rate": 0.95, "collision_rate": 0.01, "energy_j": 30.0}
    return {"rows": {"cur_s0": score, "cur_s0_nudged": score, "cur_s1": score},
            "training": {"cur_s0": training_row(30), "cur_s0_nudged": training_row(30), "cur_s1": training_row(50)}}


def test_stage_b_counts_on_from_stage_a():
    curve = curriculum_curves.curriculum_curve(training_row(30)["stages"])
    assert [(e["env_steps"], e["success"]) for e in curve] == [(30, 0.5), (40, 0.7), (50, 0.9)]


def test_each_curriculum_once_its_nudged_row_a_mark_not_a_curve():
    assert curriculum_curves.curriculum_names(results_table()) == ["cur_s0", "cur_s1"]


def test_a_file_without_stage_evaluations_is_named():
    table = results_table()
    for row in table["training"].values():
        del row["stages"][1]["evaluations"]
    with pytest.raises(SystemExit, match="evaluations"):
        curriculum_curves.curriculum_names(table)


def test_the_figure_draws_each_curve_its_scores_and_the_target(tmp_path):
    results = tmp_path / "results.json"
    results.write_text(json.dumps(results_table()))
    fig = curriculum_curves.curriculum_figure(json.loads(results.read_text()), "t")
    success = fig.axes[0]
    curves = [line for line in success.lines if len(line.get_xdata()) > 1]
    assert [list(line.get_xdata()) for line in curves] == [[30, 40, 50], [50, 60, 70], [0, 1]]  # last: the target
    assert list(curves[-1].get_ydata()) == [0.98, 0.98]
    marks = [(line.get_xdata()[0], line.get_marker()) for line in success.lines if len(line.get_xdata()) == 1]
    assert marks == [(50, "s"), (50, "*"), (70, "s")]  # s1 has no nudged row
    curriculum_curves.main(results, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 0


def test_a_missing_results_file_is_named(tmp_path):
    with pytest.raises(SystemExit, match="no results file"):
        curriculum_curves.main(tmp_path / "none.json", tmp_path / "curves.png")
