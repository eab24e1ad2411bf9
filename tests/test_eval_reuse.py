"""benchmarks/eval_reuse.py: its ratios and its refusals (the evals themselves run on the GPU)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import eval_reuse  # noqa: E402


def test_nudged_over_alone_divides_each_versions_nudged_process_by_its_lone_one():
    rows = [{"code": "before", "play": "alone", "process_s": 80.0}, {"code": "before", "play": "nudged", "process_s": 60.0},
            {"code": "after", "play": "alone", "process_s": 80.0}, {"code": "after", "play": "nudged", "process_s": 40.0}]
    assert eval_reuse.nudged_over_alone(rows) == {"before": 0.75, "after": 0.5}


def test_the_nudged_command_adds_the_late_nudge_to_the_lone_one(tmp_path):
    alone = eval_reuse.eval_command(tmp_path, 16, 1, eval_reuse.SOFT, tmp_path / "t.json", ())
    nudged = eval_reuse.eval_command(tmp_path, 16, 1, eval_reuse.SOFT, tmp_path / "t.json", eval_reuse.LATE_NUDGE)
    assert nudged == alone + list(eval_reuse.LATE_NUDGE)
    assert alone[:6] == ["-m", "mjx_harvest", "eval", "harvest", "--episodes", "16"]
    assert f"row={tmp_path}" in alone


def test_a_folder_without_a_run_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="not a run directory"):
        eval_reuse.main(run=tmp_path)


def test_a_version_without_its_label_is_refused(tmp_path):
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(SystemExit, match="LABEL=DIR"):
        eval_reuse.main(run=tmp_path, code=("=somewhere",))
