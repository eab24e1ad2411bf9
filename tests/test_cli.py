"""The command line: the results JSON it writes and its errors for bad input."""

import contextlib
import dataclasses
import io
import json
import re
import subprocess
import sys

import pytest

import mjx_harvest
from mjx_harvest import cli, policies, registry
from mjx_harvest.envs.harvest import HarvestConfig
from mjx_harvest.export import export_policy
from mjx_harvest.overrides import parse_overrides

FAST = ("control_dt_s=0.02", "episode_s=0.2")


@pytest.fixture(scope="module")
def eval_run(tmp_path_factory):
    """One ``eval harvest`` without --out, from a fresh folder holding a table with a row of
    another method, of the baselines, an exported zero policy (x_desired = the fruit,
    tau_null = 0) and the same exported as if trained with other reward weights (twice k_t,
    r_c 10): ``(folder, the table it wrote)``, what it printed in ``folder/eval.log``. The
    tests below share its compilations."""
    root = tmp_path_factory.mktemp("eval")
    fast = parse_overrides(FAST)
    env = mjx_harvest.make("harvest", **fast)
    zero = root / "zero.jaxexport"
    info = {"task": "harvest", "task_config": dataclasses.asdict(registry.make_config("harvest", **fast))}
    def zero_policy(obs):
        return obs[:, :env.action_size] * 0.0

    export_policy(zero_policy, env.observation_size, zero, info)
    reweighted = root / "reweighted.jaxexport"
    info["task_config"].update(k_t=0.6, r_c=10.0)
    export_policy(zero_policy, env.observation_size, reweighted, info)
    out = root / "runs" / "eval" / "harvest_table.json"
    out.parent.mkdir(parents=True)
    out.write_text(json.dumps({"rows": {"osc_rl": {"score": 1.0}}}))
    printed = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stdout(printed):
        patch.chdir(root)
        cli.evaluate("harvest", policy=("osc", "gravity", f"zero={zero}", f"reweighted={reweighted}"),
                     episodes=4, override=FAST)
    (root / "eval.log").write_text(printed.getvalue())
    return root, json.loads(out.read_text())


def test_eval_writes_the_results_table(eval_run):
    """Without --out, eval updates runs/eval/TASK_table.json, never the published tables."""
    root, result = eval_run
    assert not (root / "benchmarks").exists()
    for key in ("device", "date", "commit", "command", "episodes", "rows"):
        assert key in result
    assert result["episodes"] == 4 and set(result["rows"]) == {"osc", "gravity", "zero", "reweighted", "osc_rl"}
    gravity = result["rows"]["gravity"]
    # tau = g(q) holds the arm: no harvest, no collision, the whole 0.2 s, score -k_t * 0.2 s.
    assert gravity["success_rate"] == 0 and gravity["collision_rate"] == 0
    assert gravity["time_s"] == pytest.approx(0.2, rel=1e-4)
    assert gravity["score"] == pytest.approx(-0.3 * 0.2 - 0.034 * gravity["energy_j"], rel=1e-4)
    assert gravity["energy_j"] < 0.05
    assert result["rows"]["osc"]["energy_j"] > 10 * gravity["energy_j"]


def test_eval_shows_its_progress_in_a_log_file(eval_run):
    """A log file gets no live bar: each policy's episodes show a line a tenth of the way,
    up to their whole length (0.2 s of 0.02 s steps)."""
    root, _ = eval_run
    printed = (root / "eval.log").read_text()
    for name in ("osc", "gravity", "zero", "reweighted"):
        lines = re.findall(rf"^{name}: 4 episodes: (\d+)/10 steps at \d+ s$", printed, re.MULTILINE)
        assert [int(done) for done in lines] == list(range(1, 11))


def test_an_exported_zero_policy_matches_the_osc_baseline(eval_run):
    """The zero policy, exported and loaded back, gives the osc row, also when trained with
    other reward weights: every row is scored with the default reward (k_t 0.3 of the 0.2 s
    episodes is what the score would otherwise lose)."""
    rows = eval_run[1]["rows"]
    for name in ("zero", "reweighted"):
        for key in ("score", "energy_j", "time_s", "success_rate", "collision_rate"):
            assert rows[name][key] == pytest.approx(rows["osc"][key], rel=1e-5, abs=1e-6), (name, key)


def test_eval_nudges_every_policy_and_names_the_nudge(eval_run, tmp_path):
    """Noise on the posture torques moves the arm off the OSC's path on the same layouts:
    the energy differs from the un-nudged osc row, and the row says how it was nudged."""
    out = tmp_path / "nudged.json"
    cli.evaluate("harvest", policy=("osc",), episodes=4, override=FAST, out=out, nudge_std=0.5, nudge_dims="null")
    row = json.loads(out.read_text())["rows"]["osc"]
    assert row["nudge"] == {"std": 0.5, "after_s": 0.0, "dims": "null"}
    assert abs(row["energy_j"] - eval_run[1]["rows"]["osc"]["energy_j"]) > 0.01 * eval_run[1]["rows"]["osc"]["energy_j"]
    assert "nudge" not in eval_run[1]["rows"]["osc"]


def test_eval_alone_too_plays_each_policy_alone_then_nudged(eval_run, tmp_path):
    """With --alone-too one eval writes the policy's row alone, equal to the eval alone's,
    and its nudged row as NAME_nudged, which alone says how it was nudged."""
    out = tmp_path / "both.json"
    cli.evaluate("harvest", policy=("osc",), episodes=4, override=FAST, out=out, nudge_std=0.5, nudge_dims="null",
                 alone_too=True)
    rows = json.loads(out.read_text())["rows"]
    alone = eval_run[1]["rows"]["osc"]
    assert set(rows) == {"osc", "osc_nudged"} and "nudge" not in rows["osc"]
    for key in ("score", "energy_j", "time_s", "success_rate", "collision_rate"):
        assert rows["osc"][key] == pytest.approx(alone[key], rel=1e-5, abs=1e-6), key
    assert rows["osc_nudged"]["nudge"] == {"std": 0.5, "after_s": 0.0, "dims": "null"}
    assert abs(rows["osc_nudged"]["energy_j"] - alone["energy_j"]) > 0.01 * alone["energy_j"]


def test_a_policy_plays_in_its_training_config_less_its_reward_weights():
    trained = {"n_leaves": 0, "observe_obstacles": True, "k_t": 0.3, "k_e": 0.045, "r_c": 10.0}
    plays, reward = policies.split_reward("harvest", trained)
    assert plays == {"n_leaves": 0, "observe_obstacles": True}
    assert reward == {"k_e": 0.045, "r_c": 10.0}  # k_t is the default's
    assert policies.split_reward("ball_balance", {"w_tilt": 0.1, "w_effort": 1.0}) == ({}, {"w_effort": 1.0})


def test_eval_says_which_reward_weights_score_a_reweighted_policy(capsys):
    reweighted = policies.EvalPolicy("rc10", None, None, "none", {}, {}, training=None,
                                     trained_reward={"r_c": 10.0})
    cli._say_reward_weights([reweighted], HarvestConfig())
    said = " ".join(capsys.readouterr().out.split())
    assert "rc10: trained with r_c=10; scored with the evaluated config's r_c=4.7" in said


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(task="harvest", policy=("sac",)), "choose from osc, gravity"),
        (dict(task="harvset"), "tasks with one: harvest, ball_balance"),
        (dict(task="harvest", episodes=0), "--episodes must be >= 1"),
        (dict(task="harvest", override=("kp",)), "key=value"),
        (dict(task="harvest", nudge_std=-0.1), "--nudge-std must be >= 0"),
        (dict(task="harvest", nudge_std=0.1, nudge_after_s=12.0), r"--nudge-after-s must lie in \[0, 10\) s"),
        (dict(task="ball_balance", policy=("pd",), nudge_std=0.1, nudge_dims="null"), "for ball_balance use all"),
        (dict(task="harvest", alone_too=True), "--alone-too plays every policy alone beside its nudged row"),
    ],
)
def test_eval_rejects_bad_input(kwargs, message):
    with pytest.raises((SystemExit, ValueError), match=message):
        cli.evaluate(**kwargs)


def test_overrides_parse_literals():
    parsed = parse_overrides(("kp=50", "null_space=false", "fruit_low_m=(0.3,-0.2,0.3)", "name=abc"))
    assert parsed == {"kp": 50, "null_space": False, "fruit_low_m": (0.3, -0.2, 0.3), "name": "abc"}


def test_console_script_reports_a_bad_override_without_a_traceback():
    run = subprocess.run([sys.executable, "-m", "mjx_harvest", "eval", "harvest", "--override", "n_branches=0"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode != 0
    assert "n_branches" in run.stderr and "Traceback" not in run.stderr


def test_a_repeated_multi_value_flag_is_refused_and_one_is_accepted():
    with pytest.raises(ValueError, match="--config is given 2 times"):
        cli.reject_repeated_flags(["train", "harvest", "--config", "a=1", "--config=b=2"])
    cli.reject_repeated_flags(["train", "harvest", "--config", "a=1", "b=2", "--override", "kp=5"])
