"""The brax adapter and the ours-vs-brax benchmark (benchmarks/): the adapter steps as our
env does, brax's wrappers end episodes where ours do, fresh resets draw new episodes, brax's
PPO trains on it (from its own initial policy or ours), the jax shim matches jax's own
function, and the benchmark's main runs end to end on point_reach."""

import json
import sys
import types
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.wrappers.training import wrap as brax_wrap
from brax.training.agents.ppo import networks as brax_ppo_networks

import mjx_harvest
from mjx_harvest.agents.ppo import PPOConfig
from mjx_harvest.agents.ppo.networks import GaussianPolicy
from mjx_harvest.wrappers import AutoReset, Batched

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import brax_compat  # noqa: E402
import trainer_vs_brax  # noqa: E402
from brax_adapter import BraxAdapter, wrap_fresh_episodes  # noqa: E402
from trigger_env import TriggerConfig, TriggerEnv  # noqa: E402


@pytest.mark.parametrize("wrap", [brax_wrap, wrap_fresh_episodes])
def test_brax_wrappers_end_episodes_where_ours_do(wrap):
    """Time limit at step 3, a termination at step 1 of episode 2, and one in the last step
    of episode 3 (no truncation): hand-worked done and truncation, equal to our AutoReset's,
    with brax's resets and with fresh ones."""
    env = TriggerEnv(TriggerConfig())
    actions = jnp.array([0, 0, 0, 1, 0, 0, 1, 0], jnp.float32)[:, None, None]  # [T, batch 1, act 1]
    expected_done = [0, 0, 1, 1, 0, 0, 1, 0]
    expected_truncation = [0, 0, 1, 0, 0, 0, 0, 0]
    brax_env = wrap(BraxAdapter(env), episode_length=env.episode_length)
    ours = Batched(AutoReset(env), 1)
    key = jax.random.PRNGKey(0)
    brax_state, our_state = brax_env.reset(key[None]), ours.reset(key)
    done, truncation, our_done, our_truncated = [], [], [], []
    for action in actions:
        brax_state, our_state = brax_env.step(brax_state, action), ours.step(our_state, action)
        done.append(float(brax_state.done[0]))
        truncation.append(float(brax_state.info["truncation"][0]))
        our_done.append(float(our_state.done[0]))
        our_truncated.append(float(our_state.info["truncated"][0]))
    assert done == our_done == expected_done
    assert truncation == our_truncated == expected_truncation


def test_adapter_reset_and_step_equal_our_env():
    env = mjx_harvest.make("point_reach", episode_steps=4)
    adapter = BraxAdapter(env)
    key = jax.random.PRNGKey(3)
    actions = jax.random.uniform(jax.random.PRNGKey(4), (6, env.action_size), minval=-1.0, maxval=1.0)
    ours, theirs = jax.jit(env.reset)(key), jax.jit(adapter.reset)(key)
    step, brax_step = jax.jit(env.step), jax.jit(adapter.step)
    np.testing.assert_array_equal(theirs.obs, ours.obs)
    assert (adapter.observation_size, adapter.action_size, adapter.episode_length) == (4, 2, 4)
    for action in actions:  # past the time limit: the bare adapter leaves it to brax's EpisodeWrapper
        ours, theirs = step(ours, action), brax_step(theirs, action)
        np.testing.assert_array_equal(theirs.obs, ours.obs)
        np.testing.assert_array_equal(theirs.reward, ours.reward)
        np.testing.assert_array_equal(theirs.done + theirs.info["truncation"], ours.done)
        np.testing.assert_array_equal(theirs.metrics["distance_m"], ours.metrics["distance_m"])


def test_fresh_resets_draw_a_new_episode_where_brax_replays_the_first():
    """point_reach (a random target per episode), 2 envs, 3-step episodes: after the third
    step brax's wrapper restarts each env at its first observation; the fresh one at the
    episode that env's third split key draws, a new target; in between both step alike."""
    env = mjx_harvest.make("point_reach", episode_steps=3)
    adapter = BraxAdapter(env)
    keys = jax.random.split(jax.random.PRNGKey(5), 2)
    replayed, fresh = brax_wrap(adapter, episode_length=3), wrap_fresh_episodes(adapter, episode_length=3)
    brax_state, fresh_state = replayed.reset(keys), fresh.reset(keys)
    reset_key = keys
    action = jnp.full((2, env.action_size), 0.3)
    for step in range(3):
        brax_state, fresh_state = replayed.step(brax_state, action), fresh.step(fresh_state, action)
        new_key, reset_key = jnp.moveaxis(jax.vmap(jax.random.split)(reset_key), 1, 0)
        if step < 2:
            np.testing.assert_array_equal(fresh_state.obs, brax_state.obs)
    assert fresh_state.done.tolist() == brax_state.done.tolist() == [1.0, 1.0]
    first_obs = jax.vmap(adapter.reset)(keys).obs
    np.testing.assert_array_equal(brax_state.obs, first_obs)
    np.testing.assert_array_equal(fresh_state.obs, jax.vmap(adapter.reset)(new_key).obs)
    assert np.all(np.abs(np.asarray(fresh_state.obs) - np.asarray(first_obs)).max(axis=1) > 1e-3)
    np.testing.assert_array_equal(fresh_state.info["reset_key"], reset_key)


def test_brax_ppo_can_start_from_our_initial_policy():
    """With ``BraxOptions(start="ours")`` brax's policy network starts as ours: the std is
    exp(init_log_std) in every state and dimension, and the mean is as near 0 as ours (the
    same initialiser on its last layer), where brax's own start spreads about 0.69 around a
    mean that varies about six times as much from state to state (0.30 against 0.054 here)."""
    config = PPOConfig().validated(hidden=(64, 64), init_log_std=-1.5)
    obs = jax.random.normal(jax.random.PRNGKey(1), (256, 6))

    def brax_start(start):
        settings = trainer_vs_brax.brax_ppo_settings(config, trainer_vs_brax.BraxOptions(start=start))
        networks = brax_ppo_networks.make_ppo_networks(6, 3, **trainer_vs_brax.brax_network_kwargs(
            settings["network"]))
        params = networks.policy_network.init(jax.random.PRNGKey(2))
        out = networks.policy_network.apply(None, params, obs)
        return out if start == "ours" else jnp.split(out, 2, axis=-1)

    loc, scale = brax_start("ours")
    np.testing.assert_allclose(scale, np.full((256, 3), np.exp(-1.5)), rtol=1e-6)
    ours = GaussianPolicy(hidden=(64, 64), action_size=3, init_log_std=-1.5)
    our_mean, _ = ours.apply(ours.init(jax.random.PRNGKey(2), obs), obs)
    assert 0.5 < float(jnp.std(loc) / jnp.std(our_mean)) < 2.0
    brax_loc, brax_raw_scale = brax_start("brax")
    assert float(jnp.std(brax_loc)) > 3 * float(jnp.std(loc))
    assert float(jnp.std(jax.nn.softplus(brax_raw_scale))) > 0.01  # state-dependent
    with pytest.raises(SystemExit, match="PPO's initial policy only"):
        trainer_vs_brax.brax_sac_settings(config, trainer_vs_brax.BraxOptions(start="ours"))


@pytest.fixture
def shimmed():
    """brax's trainers with the shim in place of jax's function, as on jax >= 0.10 (and
    without the recompilation that jax 0.9.2's mesh axis name costs, see brax_compat)."""
    jax.device_put_replicated = brax_compat.device_put_replicated
    yield
    del jax.device_put_replicated  # jax's own again, behind its module __getattr__


@pytest.mark.parametrize("options", [trainer_vs_brax.BraxOptions(),
                                     trainer_vs_brax.BraxOptions(start="ours", resets="fresh")])
def test_brax_ppo_trains_on_the_adapter_and_reports_our_metrics(shimmed, options):
    """brax's PPO through the benchmark's translation of our config: two epochs of one
    train step (8 envs x 5 steps), evaluated before, between and after; brax's own way and
    with our initial policy and fresh resets."""
    env = mjx_harvest.make("point_reach")
    config = PPOConfig().validated(num_envs=8, unroll_length=5, num_minibatches=2, update_epochs=1,
                                   total_env_steps=80, chunk_train_steps=1, hidden=(16,), eval_episodes=4)
    reports = []
    trainer_vs_brax.train_brax(env, "ppo", config, lambda step, metrics: reports.append((step, metrics)), seed=0,
                               options=options)
    assert [step for step, _ in reports] == [0, 40, 80]
    for _, metrics in reports:
        assert metrics["eval/avg_episode_length"] == env.episode_length
        # the return sums -distance over the 50 steps of a full episode
        assert metrics["eval/episode_reward"] == pytest.approx(-metrics["eval/episode_distance_m"], rel=1e-5)
        assert metrics["eval/episode_distance_m"] > 0


def test_shim_matches_jax_device_put_replicated(monkeypatch):
    devices = jax.local_devices()
    tree = {"a": jnp.arange(3.0), "b": (np.int32(7), jnp.ones((2, 2)))}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # jax 0.9.2 warns: it goes in 0.10
        reference = jax.device_put_replicated(tree, devices)
    shimmed = brax_compat.device_put_replicated(tree, devices)
    for ref, got in zip(jax.tree.leaves(reference), jax.tree.leaves(shimmed)):
        assert (got.shape, got.dtype) == (ref.shape, ref.dtype)
        np.testing.assert_array_equal(got, ref)
        assert got.sharding.device_set == ref.sharding.device_set
        assert got.sharding.spec == (brax_compat.BRAX_PMAP_AXIS,)
    assert not brax_compat.install()  # this jax (0.9.2) still has its own
    bare_jax = types.SimpleNamespace()  # a jax without the function, as jax >= 0.10
    monkeypatch.setattr(brax_compat, "jax", bare_jax)
    assert brax_compat.install() and bare_jax.device_put_replicated is brax_compat.device_put_replicated


def make_run(budget_s=100.0, warmup=0):
    target = trainer_vs_brax.Target("score", -1.0)
    return trainer_vs_brax.Run("ours", "sac", {}, {}, target, budget_s=budget_s, warmup_env_steps=warmup)


def test_run_stops_at_target_or_before_the_budget_and_measures_steady_throughput():
    run = make_run(warmup=150)
    assert not run.record(wall_s=30.0, env_steps=100, train_s=25.0, value=-9.0)  # compiled in here
    assert not run.record(wall_s=40.0, env_steps=200, train_s=30.0, value=-5.0)
    assert run.env_steps_per_s is None  # one point past the warm-up
    assert not run.record(wall_s=50.0, env_steps=300, train_s=35.0, value=-2.0)
    assert run.env_steps_per_s == pytest.approx(100 / 5.0)
    assert run.record(wall_s=60.0, env_steps=400, train_s=40.0, value=-0.5)
    assert (run.stopped, run.time_to_target_s, run.best_value) == ("target", 60.0, -0.5)
    late = make_run(budget_s=65.0)
    for wall_s, steps in ((40.0, 100), (50.0, 200)):
        late.record(wall_s=wall_s, env_steps=steps, train_s=wall_s / 2, value=-3.0)
    assert late.record(wall_s=60.0, env_steps=300, train_s=30.0, value=-3.0)  # 60 + 10 > 65
    assert (late.stopped, late.time_to_target_s) == ("budget", None)
    # The first trained interval holds the compilation: it predicts nothing, so one more
    # follows it unless it ended past the budget; then the last interval predicts.
    brax = make_run(budget_s=1000.0)
    assert not brax.record(wall_s=250.0, env_steps=0, train_s=None, value=-9.0)  # untrained
    assert not brax.record(wall_s=850.0, env_steps=100, train_s=300.0, value=-3.0)  # 850 + 600 > 1000
    assert brax.record(wall_s=950.0, env_steps=200, train_s=330.0, value=-3.0)  # 950 + 100 > 1000
    ours = make_run(budget_s=100.0)
    assert not ours.record(wall_s=60.0, env_steps=100, train_s=30.0, value=-3.0)  # 60 + 60 > 100
    assert not ours.record(wall_s=70.0, env_steps=200, train_s=40.0, value=-3.0)  # 70 + 10 <= 100
    past = make_run(budget_s=50.0)
    assert past.record(wall_s=60.0, env_steps=100, train_s=30.0, value=-3.0)
    assert past.stopped == "budget"


def test_main_runs_end_to_end_on_point_reach(shimmed, tmp_path):
    """SAC (the algorithm with a warm-up) with a target no return reaches: three evaluations
    each, the JSON after them, brax first as asked; brax's PPO path is the test above."""
    out = tmp_path / "trainer_vs_brax.json"
    trainer_vs_brax.main(task="point_reach", algos=("sac",), trainers=("brax", "ours"), num_envs=8, budget_s=120.0,
                         sweep=("sac:total_env_steps=1536 hidden=(16,16) buffer_size=2048 learning_starts=256 "
                                "batch_size=16 updates_per_step=1",),
                         eval_every_env_steps=512, eval_episodes=4, target_metric="score", target_threshold=0.0,
                         out=out)
    result = json.loads(out.read_text())
    assert {"device", "date", "commit", "command"} <= set(result) and result["task"] == "point_reach"
    entry = result["sac"]
    assert entry["ours_time_to_target_s"] is None and entry["brax_time_to_target_s"] is None  # returns are < 0
    assert "brax did not reach" in entry["note"] and entry["num_envs"] == 8
    assert entry["brax_settings"]["episode_resets"] == "first_state" and entry["brax_settings"]["num_envs"] == 8
    assert entry["measured"]["budget_s"] == 120.0 and entry["measured"]["commit"] == result["commit"]
    for trainer in ("ours", "brax"):
        assert entry[f"{trainer}_env_steps_per_s"] > 0 and entry[f"{trainer}_best_score"] < 0
    runs = result["sweep"]["sac"]
    assert [r["trainer"] for r in runs] == ["brax", "ours"]
    assert all(r["stopped"] == "total_env_steps" and r["curve"][-1]["env_steps"] == 1536 for r in runs)
    with pytest.raises(SystemExit, match="target-metric"):  # harvest's success: point_reach has none
        trainer_vs_brax.main(task="point_reach", out=out)


def test_a_later_call_keeps_the_algorithms_it_did_not_measure_with_their_provenance(tmp_path):
    """The top level is the latest call's; an earlier algorithm keeps its summary, its sweep
    and its ``measured`` (device, commit, budget of the call that measured it)."""
    out = tmp_path / "trainer_vs_brax.json"
    header = {"task": "harvest", "target": {"metric": "success", "threshold": 0.98}}
    sac_measured = {"device": "H100", "commit": "aaa", "budget_s": 120.0}
    out.write_text(json.dumps({**header, "commit": "aaa", "budget_s": 120.0,
                               "sac": {"ours_best_success": 0.1, "measured": sac_measured},
                               "sweep": {"sac": ["sac run"]}}))
    later = {**header, "commit": "bbb", "budget_s": 215.0, "ppo": {"ours_best_success": 0.5, "measured": {}},
             "sweep": {"ppo": ["ppo run"]}}
    merged = trainer_vs_brax.merged_with_earlier(out, later)
    assert (merged["commit"], merged["budget_s"]) == ("bbb", 215.0)
    assert merged["sac"] == {"ours_best_success": 0.1, "measured": sac_measured}
    assert merged["sweep"] == {"sac": ["sac run"], "ppo": ["ppo run"]}
    other_target = {**later, "target": {"metric": "score", "threshold": 0.0}}
    assert trainer_vs_brax.merged_with_earlier(out, other_target) == other_target


def test_an_interrupted_call_keeps_the_evaluations_so_far(monkeypatch, tmp_path):
    """The JSON is written after every evaluation: a Ctrl-C (or ``timeout -s INT``) after
    two of ours marks that run ``interrupted`` with both points, and main exits 130."""
    def two_evaluations_then_ctrl_c(spec, run):
        for step in (1, 2):
            run.record(wall_s=10.0 * step, env_steps=64 * step, train_s=5.0 * step, value=-3.0 / step)
        assert json.loads(out.read_text())["sweep"]["ppo"][0]["stopped"] == "running"
        raise KeyboardInterrupt

    out = tmp_path / "trainer_vs_brax.json"
    monkeypatch.setattr(trainer_vs_brax, "run_ours", two_evaluations_then_ctrl_c)
    with pytest.raises(SystemExit) as stop:
        trainer_vs_brax.main(task="point_reach", algos=("ppo",), trainers=("ours",), target_metric="score",
                             target_threshold=0.0, out=out)
    assert stop.value.code == 130
    (run,) = json.loads(out.read_text())["sweep"]["ppo"]
    assert run["stopped"] == "interrupted" and [p["env_steps"] for p in run["curve"]] == [64, 128]
    assert run["best_score"] == -1.5
