"""benchmarks/curriculum_compile_ahead.py: the rows it builds from the stages' summaries."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import curriculum_compile_ahead  # noqa: E402


def write_summary(run_dir: Path, compile_s: float, env_steps: int, wall_clock_s: float) -> None:
    run_dir.mkdir(parents=True)
    summary = {"task": "harvest", "algo": "ppo", "seeds": 1, "eval_return": [0.1], "best_seed": 0,
               "wall_clock_s": wall_clock_s, "env_steps": env_steps, "finished": False, "compile_s": compile_s}
    (run_dir / "summary.json").write_text(json.dumps(summary))


def test_a_curriculum_row_is_its_stages_summaries_and_their_sum(tmp_path):
    write_summary(tmp_path / "a", 184.0, 160, 235.0)
    write_summary(tmp_path / "b", 33.0, 576, 202.0)
    row = curriculum_compile_ahead.curriculum_row(tmp_path, True, 457.0)
    assert row == {"precompile": True, "stage_a": {"compile_s": 184.0, "env_steps": 160, "wall_clock_s": 235.0},
                   "stage_b": {"compile_s": 33.0, "env_steps": 576, "wall_clock_s": 202.0}, "total_s": 457.0,
                   "env_steps": 736}
    assert curriculum_compile_ahead.stage_cells(row["stage_b"]) == ["33", "576", "202"]


def test_a_stage_without_summary_is_named(tmp_path):
    write_summary(tmp_path / "a", 1.0, 32, 2.0)
    with pytest.raises(SystemExit, match=r"b has no summary.json: the stage did not finish"):
        curriculum_compile_ahead.curriculum_row(tmp_path, False, 3.0)


def test_an_existing_runs_folder_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="would skip a stage A it finds trained"):
        curriculum_compile_ahead.main(runs=tmp_path)
