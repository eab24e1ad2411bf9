"""``RunDir.lineage_training``: a warm-started run's training with that of its sources, on
run directories written by hand (a config and a summary each), checked against sums done
by hand."""

import json

import pytest

from mjx_harvest import cli, policies
from mjx_harvest.results_table import training_cell
from mjx_harvest.run_dir import RunDir, RunSpec


def run_with_summary(root, wall_clock_s: float, env_steps: int, init_from=None, finished=False,
                     best_seed=0) -> RunDir:
    """A point_reach PPO run directory at ``root`` whose summary says it trained
    ``env_steps`` env steps in ``wall_clock_s`` seconds and exported seed ``best_seed``."""
    run = RunDir(root)
    run.write_spec(RunSpec.new("point_reach", "ppo", {}, {}, init_from=None if init_from is None else str(init_from)))
    run.summary.write_text(json.dumps({"task": "point_reach", "algo": "ppo", "seeds": 1, "best_seed": best_seed,
                                       "eval_return": [0.0], "wall_clock_s": wall_clock_s,
                                       "env_steps": env_steps, "finished": finished}))
    return run


def test_a_fresh_run_is_its_own_training(tmp_path):
    run = run_with_summary(tmp_path / "a", 231.0, 307_200)
    assert run.lineage_training() == run.training()
    assert "stages" not in run.lineage_training()


def test_a_curriculum_sums_its_stages_first_trained_first(tmp_path):
    a = run_with_summary(tmp_path / "a", 231.0, 307_200)
    b = run_with_summary(tmp_path / "b", 311.0, 614_400, init_from=a.root)
    c = run_with_summary(tmp_path / "c", 50.5, 102_400, init_from=b.root, finished=True)
    whole = c.lineage_training()
    assert whole["wall_clock_s"] == pytest.approx(592.5) and whole["env_steps"] == 1_024_000
    assert whole["finished"] is True and whole["algo"] == "ppo" and whole["seeds"] == 1
    assert [s["run_dir"] for s in whole["stages"]] == [str(a.root), str(b.root), str(c.root)]
    assert [s["env_steps"] for s in whole["stages"]] == [307_200, 614_400, 102_400]
    assert b.lineage_training()["wall_clock_s"] == pytest.approx(542.0)
    assert cli._training_row(whole)["stages"] == whole["stages"]  # what eval writes under "training"


def test_each_stage_lists_the_exported_seeds_evaluations(tmp_path):
    a = run_with_summary(tmp_path / "a", 231.0, 307_200, best_seed=1)
    rows = [{"chunk": 0, "seed": 0, "env_steps": 100, "wall_clock_s": 5.0, "episode_return": -1.0, "eval_success": 0.1},
            {"chunk": 0, "seed": 1, "env_steps": 100, "wall_clock_s": 5.0, "episode_return": -2.0, "eval_success": 0.2,
             "eval_energy_j": 3.0},
            {"chunk": 1, "seed": 1, "env_steps": 200, "wall_clock_s": 9.0, "episode_return": -1.5}]  # no evaluation
    a.metrics.write_text("".join(json.dumps(row) + "\n" for row in rows))
    b = run_with_summary(tmp_path / "b", 311.0, 614_400, init_from=a.root)
    stages = b.lineage_training()["stages"]
    assert stages[0]["evaluations"] == [{"env_steps": 100, "wall_clock_s": 5.0, "success": 0.2, "energy_j": 3.0}]
    assert "evaluations" not in stages[1]  # b logged none


def test_each_stage_names_its_device_commit_and_command_and_the_whole_none(tmp_path):
    """Each stage was trained by its own command, perhaps on another card: the stage says
    which, and the whole does not pass off its last stage's as its own."""
    a = run_with_summary(tmp_path / "a", 231.0, 307_200)
    b = run_with_summary(tmp_path / "b", 311.0, 614_400, init_from=a.root)
    for run, device, command in ((a, "NVIDIA H100 80GB HBM3", "python -m mjx_harvest train point_reach --out a"),
                                 (b, "NVIDIA H200", "python -m mjx_harvest train point_reach --init-from a --out b")):
        summary = json.loads(run.summary.read_text())
        run.summary.write_text(json.dumps({**summary, "device": device, "commit": "abc", "command": command}))
    whole = b.lineage_training()
    assert [(s["device"], s["command"]) for s in whole["stages"]] == [
        ("NVIDIA H100 80GB HBM3", "python -m mjx_harvest train point_reach --out a"),
        ("NVIDIA H200", "python -m mjx_harvest train point_reach --init-from a --out b")]
    assert not {"device", "commit", "command", "compile_s"} & set(whole)
    assert a.lineage_training()["device"] == "NVIDIA H100 80GB HBM3"  # a fresh run: its own


def test_a_best_evaluated_policy_counts_its_sources_and_its_chunk(tmp_path):
    """A warm-started run's best chunk is scored with its sources' training and its own up
    to that chunk (its info's), not the run's to the end nor that chunk's alone."""
    a = run_with_summary(tmp_path / "a", 231.0, 307_200)
    b = run_with_summary(tmp_path / "b", 311.0, 614_400, init_from=a.root)
    upto = {"algo": "ppo", "seeds": 1, "wall_clock_s": 150.0, "env_steps": 409_600, "finished": False}
    whole = policies._training(b, b.best_policy, {"training": upto})
    assert whole["env_steps"] == 716_800 and whole["wall_clock_s"] == pytest.approx(381.0)
    assert [s["env_steps"] for s in whole["stages"]] == [307_200, 409_600]
    assert policies._training(b, b.policy, {"training": upto})["env_steps"] == 921_600
    loose = tmp_path / "loose"  # an artifact outside any run directory: its info's
    assert policies._training(RunDir(loose), loose / "policy_best.jaxexport", {"training": upto}) == upto


def test_a_moved_curriculum_finds_its_source_beside_it(tmp_path):
    """The source named as given is gone, but a run of its name lies beside this one."""
    run_with_summary(tmp_path / "moved" / "a", 231.0, 307_200)
    b = run_with_summary(tmp_path / "moved" / "b", 311.0, 614_400, init_from=tmp_path / "old" / "a")
    assert b.lineage_training()["env_steps"] == 921_600


def test_a_source_no_longer_on_disk_is_named_and_not_counted(tmp_path):
    b = run_with_summary(tmp_path / "b", 311.0, 614_400, init_from=tmp_path / "gone")
    whole = b.lineage_training()
    assert whole["stages"][0] == {"run_dir": str(tmp_path / "gone"), "missing": True}
    assert whole["wall_clock_s"] == 311.0 and whole["env_steps"] == 614_400


def test_a_run_warm_started_from_itself_is_an_error(tmp_path):
    a = run_with_summary(tmp_path / "a", 1.0, 10, init_from=tmp_path / "a")
    with pytest.raises(ValueError, match="warm-started from itself"):
        a.lineage_training()


def test_the_eval_table_says_how_each_row_was_trained(tmp_path):
    a = run_with_summary(tmp_path / "a", 231.0, 307_200)
    b = run_with_summary(tmp_path / "b", 311.4, 614_400, init_from=a.root)
    assert training_cell(b.lineage_training()) == "921,600 steps, 542 s, 2 stages, cut"
    assert training_cell({**a.training(), "finished": True}) == "307,200 steps, 231 s"
    assert training_cell(None) == "-"
