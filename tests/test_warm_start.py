"""Warm starts (``train --init-from``): a new run starts from the source run's learned
fields (best seed, every seed of the new run) and nothing else, and bad sources are clear
errors before anything compiles."""

import dataclasses
import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_harvest import cli, trainer, warm_start
from mjx_harvest.agents.mlp import MLP
from mjx_harvest.agents.ppo.networks import ValueNetwork
from mjx_harvest.agents.running_stats import RunningStats
from mjx_harvest.algorithms import get_algorithm
from mjx_harvest.checkpoints import CheckpointError
from mjx_harvest.run_dir import RunDir, RunSpec
from tests.test_train import PPO_SMALL, SAC_SMALL, latest_state, spec_of


SMALL = {"ppo": PPO_SMALL, "sac": SAC_SMALL}
# What a warm start leaves fresh, per learner.
FRESH_FIELDS = {"ppo": ("opt_state", "env_state", "episode_return", "key", "train_steps", "env_steps"),
                "sac": ("actor_opt_state", "critic_opt_state", "alpha_opt_state", "buffer", "env_state",
                        "episode_return", "noise", "key", "env_steps", "update_steps")}


def finished_run(root, algo: str) -> tuple[RunDir, RunSpec]:
    """A finished two-seed run of ``algo`` on point_reach in ``root``."""
    run, spec = RunDir(root), spec_of(algo, SMALL[algo])
    trainer.train_run(run, spec)
    return run, spec


@pytest.fixture(scope="module")
def ppo_source(tmp_path_factory):
    return finished_run(tmp_path_factory.mktemp("source"), "ppo")


def best_seed_fields(run: RunDir, spec: RunSpec) -> dict:
    """The learned fields of the run's best seed (by its summary), read independently of
    ``warm_start``."""
    seed = json.loads(run.summary.read_text())["best_seed"]
    state = latest_state(run, spec)[1]
    return {name: jax.tree.map(lambda x: x[seed], getattr(state, name))
            for name in get_algorithm(spec.algo).learned_fields}


def fresh_state(spec: RunSpec):
    _, chunked = trainer.build_run(spec)
    return jax.jit(trainer.over_seeds(chunked.init, spec.seeds))(trainer.seed_keys(spec))


def warm_started(spec: RunSpec, fresh):
    """``trainer.warm_started`` of the fresh state [seeds, ...] of ``spec``'s env."""
    return trainer.warm_started(spec, fresh, trainer.build_run(spec)[0])


def assert_tree_equal(a, b):
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_warm_state_has_the_source_networks_in_every_seed_and_fresh_rest(algo, ppo_source, tmp_path):
    source, source_spec = ppo_source if algo == "ppo" else finished_run(tmp_path, algo)
    spec = dataclasses.replace(spec_of(algo, SMALL[algo], seeds=3, arena_m=1.5), init_from=str(source.root))
    fresh = fresh_state(spec)
    warm = warm_started(spec, fresh)
    expected = best_seed_fields(source, source_spec)
    for name, fields in expected.items():
        for seed in range(3):
            assert_tree_equal(jax.tree.map(lambda x: x[seed], getattr(warm, name)), fields)
    assert float(expected["obs_stats"].count) > 0  # the source's statistics, not fresh ones
    assert set(expected) | set(FRESH_FIELDS[algo]) == {f.name for f in dataclasses.fields(warm)}
    for name in FRESH_FIELDS[algo]:
        assert_tree_equal(getattr(warm, name), getattr(fresh, name))


def test_a_warm_run_trains_on_from_the_source(ppo_source, tmp_path):
    """With a vanishing learning rate the warm run ends where the source's best seed ended
    (a fresh run would not) and its config names the source, so --resume keeps it."""
    source, source_spec = ppo_source
    spec = dataclasses.replace(spec_of("ppo", {**PPO_SMALL, "learning_rate": 1e-12}, seeds=1),
                               init_from=str(source.root))
    run = RunDir(tmp_path)
    trainer.train_run(run, spec)
    ended = latest_state(run, spec)[1]
    expected = best_seed_fields(source, source_spec)["params"]
    for x, y in zip(jax.tree.leaves(ended.params), jax.tree.leaves(expected)):
        np.testing.assert_allclose(x[0], y, rtol=1e-5, atol=1e-7)
    assert int(ended.env_steps[0]) == PPO_SMALL["total_env_steps"]  # env steps counted from 0
    assert run.read_spec() == spec and run.read_spec().init_from == str(source.root)


def is_first_kernel(path) -> bool:
    return jax.tree_util.keystr(path).endswith("['Dense_0']['kernel']")


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_a_run_that_observes_more_starts_acting_as_the_source(algo, ppo_source, tmp_path):
    """Onto point_reach with the goal distance appended (5 inputs, the source's 4): the warm
    policy acts as the source's whatever the fifth input, every network is the source's with
    zero rows for it in its first layer, and the fifth input's statistics are its reset
    observations' (mean, variance) at the source's sample count."""
    source, source_spec = ppo_source if algo == "ppo" else finished_run(tmp_path, algo)
    spec = dataclasses.replace(spec_of(algo, SMALL[algo], seeds=1, observe_distance=True), init_from=str(source.root))
    fresh = fresh_state(spec)
    warm = jax.tree.map(lambda x: x[0], warm_started(spec, fresh))
    seed = json.loads(source.summary.read_text())["best_seed"]
    source_state = jax.tree.map(lambda x: x[seed], latest_state(source, source_spec)[1])
    obs = np.asarray(jax.random.normal(jax.random.PRNGKey(2), (9, 5)))
    act = get_algorithm(algo).deterministic_policy(spec.algo_config, trainer.build_run(spec)[0], warm)
    source_act = get_algorithm(algo).deterministic_policy(source_spec.algo_config, trainer.build_run(source_spec)[0],
                                                          source_state)
    np.testing.assert_allclose(act(obs), source_act(obs[:, :4]), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(act(obs), act(obs * np.array([1, 1, 1, 1, -7.0])), rtol=1e-6, atol=1e-7)
    first_kernels = []
    for name in set(get_algorithm(algo).learned_fields) - {"obs_stats"}:
        widened = getattr(warm, name)
        first_kernels += [leaf for path, leaf in jax.tree_util.tree_leaves_with_path(widened) if is_first_kernel(path)]
        without_new_rows = jax.tree_util.tree_map_with_path(
            lambda path, x: np.delete(np.asarray(x), 4, axis=0) if is_first_kernel(path) else x, widened)
        assert_tree_equal(without_new_rows, getattr(source_state, name))
    assert len(first_kernels) == (2 if algo == "ppo" else 5)  # policy and value; actor and twin (target) critics
    assert all(np.all(np.asarray(kernel)[4] == 0) for kernel in first_kernels)
    stats, source_stats = warm.obs_stats, source_state.obs_stats
    distance = np.asarray(fresh.env_state.obs)[..., 4].ravel()
    assert distance.var() > 0
    np.testing.assert_array_equal(stats.mean[:4], source_stats.mean)
    np.testing.assert_array_equal(stats.m2[:4], source_stats.m2)
    np.testing.assert_allclose([stats.mean[4], stats.m2[4] / stats.count], [distance.mean(), distance.var()],
                               rtol=1e-5)


@pytest.mark.parametrize("change, error, message", [
    (dict(algo="sac"), ValueError, "algorithm 'ppo'"),
    (dict(task="harvest"), ValueError, "task 'point_reach'"),
])
def test_a_source_of_another_learner_or_task_is_refused_before_compiling(ppo_source, tmp_path, monkeypatch,
                                                                         change, error, message):
    source, _ = ppo_source
    fields = SAC_SMALL if change.get("algo") == "sac" else PPO_SMALL
    spec = RunSpec.new(change.get("task", "point_reach"), change.get("algo", "ppo"), fields, {},
                       init_from=str(source.root))
    monkeypatch.setattr(trainer, "compile_run", lambda spec: pytest.fail("compiled before refusing"))
    with pytest.raises(error, match=message):
        trainer.train_run(RunDir(tmp_path), spec)


def test_a_source_that_observes_a_part_this_run_lacks_is_refused_before_compiling(ppo_source, tmp_path,
                                                                                    monkeypatch):
    """A source whose config observes the goal distance (its checkpoint copied from a run
    that did not: nothing of it is read), onto a run that does not observe it."""
    source = RunDir(tmp_path / "source")
    shutil.copytree(ppo_source[0].root, source.root)
    source.write_spec(spec_of("ppo", PPO_SMALL, observe_distance=True))
    spec = RunSpec.new("point_reach", "ppo", PPO_SMALL, {}, init_from=str(source.root))
    monkeypatch.setattr(trainer, "compile_run", lambda spec: pytest.fail("compiled before refusing"))
    with pytest.raises(ValueError, match="observes 'distance' \\(1 numbers\\) and this run observes none of it"):
        trainer.train_run(RunDir(tmp_path / "warm"), spec)


def test_a_set_encoding_source_this_run_would_widen_is_refused_before_compiling(ppo_source, tmp_path, monkeypatch):
    """A harvest source that sees the canopy through a set encoder (its checkpoint copied
    from another run: nothing of it is read) onto a run that also sees the stem: its first
    layers cannot be widened, and that is said before anything compiles."""
    source = RunDir(tmp_path / "source")
    shutil.copytree(ppo_source[0].root, source.root)
    sets = {**PPO_SMALL, "set_width": 4}
    source.write_spec(RunSpec.new("harvest", "ppo", sets, {"observe_obstacles": True}))
    spec = RunSpec.new("harvest", "ppo", sets, {"observe_obstacles": True, "observe_stem": True},
                       init_from=str(source.root))
    monkeypatch.setattr(trainer, "compile_run", lambda spec: pytest.fail("compiled before refusing"))
    with pytest.raises(ValueError, match="encode sets of items .* set set_width=0"):
        trainer.train_run(RunDir(tmp_path / "warm"), spec)
    same = RunSpec.new("harvest", "ppo", sets, {"observe_obstacles": True}, init_from=str(source.root))
    trainer.check_warm_start(same)  # the same parts: nothing to widen


def test_a_source_without_checkpoint_or_config_is_an_error(tmp_path):
    empty = RunDir(tmp_path / "empty")
    empty.write_spec(spec_of("ppo", PPO_SMALL))
    for source, error, message in ((empty, CheckpointError, "no checkpoint"),
                                   (RunDir(tmp_path / "nothing"), FileNotFoundError, "not a run directory")):
        spec = RunSpec.new("point_reach", "ppo", PPO_SMALL, {}, init_from=str(source.root))
        with pytest.raises(error, match=message):
            warm_start.source_of(spec)


def test_other_network_sizes_are_named(ppo_source):
    source, _ = ppo_source
    spec = RunSpec.new("point_reach", "ppo", {**PPO_SMALL, "hidden": (8, 8)}, {}, seeds=1,
                       init_from=str(source.root))
    with pytest.raises(ValueError, match="params do not fit"):
        warm_started(spec, fresh_state(spec))


def test_cli_refuses_resume_with_init_from(tmp_path):
    with pytest.raises(SystemExit, match="give one of them"):
        cli.train("point_reach", resume=tmp_path, init_from=tmp_path)


# A source that sees the canopy, and a run that also sees the time and the stem: its new parts
# come before the canopy's (harvest's observation_blocks order), not after all of the source's.
SIGHTED = (("paper", 23), ("obstacles", 63))
SIGHTED_TIMED_STEM = (("paper", 23), ("time", 1), ("stem", 3), ("obstacles", 63))


def test_input_rows_match_the_source_parts_by_name():
    rows = warm_start.input_rows(SIGHTED, SIGHTED_TIMED_STEM)
    np.testing.assert_array_equal(rows, list(range(23)) + list(range(27, 90)))
    np.testing.assert_array_equal(warm_start.input_rows(SIGHTED, SIGHTED), np.arange(86))
    with pytest.raises(ValueError, match="observes 'obstacles' \\(63 numbers\\) and this run observes none of it"):
        warm_start.input_rows(SIGHTED, (("paper", 23), ("stem", 3)))
    with pytest.raises(ValueError, match="observes 'obstacles' \\(63 numbers\\) and this run observes 45 numbers"):
        warm_start.input_rows(SIGHTED, (("paper", 23), ("obstacles", 45)))


def test_a_network_widened_between_its_inputs_computes_what_the_source_did():
    """Source [86] -> ours [90] with 4 new inputs at 23..26: the widened network on any
    observation equals the source's on the source's inputs of it, and the new inputs'
    statistics are those of the reset observations at the source's sample count."""
    net = MLP((16,), 2)
    source_obs = jax.random.normal(jax.random.PRNGKey(0), (5, 86))
    stats = RunningStats(count=jnp.asarray(40.0), mean=jnp.linspace(-1, 1, 86), m2=jnp.linspace(1, 3, 86))
    learned = {"policy": net.init(jax.random.PRNGKey(1), source_obs), "obs_stats": stats}
    rows = warm_start.input_rows(SIGHTED, SIGHTED_TIMED_STEM)
    new_obs = jax.random.normal(jax.random.PRNGKey(2), (12, 90)) * 2 + 1
    widened = warm_start.widen_inputs(learned, rows, new_obs)
    obs = jax.random.normal(jax.random.PRNGKey(3), (5, 90))
    np.testing.assert_allclose(net.apply(widened["policy"], obs), net.apply(learned["policy"], obs[:, rows]),
                               rtol=1e-6, atol=1e-6)
    new = np.setdiff1d(np.arange(90), rows)
    np.testing.assert_array_equal(new, [23, 24, 25, 26])
    out = widened["obs_stats"]
    np.testing.assert_array_equal(out.mean[rows], stats.mean)
    np.testing.assert_array_equal(out.m2[rows], stats.m2)
    np.testing.assert_allclose(out.mean[new], np.asarray(new_obs)[:, new].mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(out.m2[new] / 40.0, np.asarray(new_obs)[:, new].var(axis=0), rtol=1e-5)


def test_a_set_encoded_network_is_not_widened_silently():
    value = ValueNetwork((8,), sets=((23, 7, 9),), set_width=4)
    learned = {"value": value.init(jax.random.PRNGKey(0), jnp.zeros((1, 86))),
               "obs_stats": RunningStats(count=jnp.asarray(1.0), mean=jnp.zeros(86), m2=jnp.ones(86))}
    rows = warm_start.input_rows(SIGHTED, SIGHTED_TIMED_STEM)
    with pytest.raises(ValueError, match="set_width=0"):
        warm_start.widen_inputs(learned, rows, jnp.zeros((2, 90)))
