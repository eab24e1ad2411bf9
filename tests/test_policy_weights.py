"""The exported weights beside an artifact: a run copied without its checkpoints exports,
plays and warm-starts as the original does, and bad weights are clear errors."""

import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mjx_harvest
from mjx_harvest import cli, policies, trainer
from mjx_harvest.checkpoints import CheckpointError
from mjx_harvest.evaluate import make_evaluate
from mjx_harvest.export import ArtifactTooNew, policy_info
from mjx_harvest.nudge import no_nudge, nudgeable
from mjx_harvest.policy_weights import load_weights, save_weights, weights_path
from mjx_harvest.run_dir import RunDir, RunSpec
from tests.test_train import PPO_SMALL, SAC_SMALL, spec_of
from tests.test_warm_start import assert_tree_equal, fresh_state, warm_started

SMALL = {"ppo": PPO_SMALL, "sac": SAC_SMALL}


@pytest.fixture(scope="module", params=["ppo", "sac"])
def runs(request, tmp_path_factory):
    """A finished two-seed run and a copy of it without its checkpoints."""
    algo = request.param
    run = RunDir(tmp_path_factory.mktemp(f"{algo}_run"))
    trainer.train_run(run, spec_of(algo, SMALL[algo]))
    copy = RunDir(tmp_path_factory.mktemp(f"{algo}_copy") / "run")
    shutil.copytree(run.root, copy.root, ignore=shutil.ignore_patterns("checkpoints"))
    return algo, run, copy


def some_obs() -> jax.Array:
    return jax.random.normal(jax.random.PRNGKey(7), (6, mjx_harvest.make("point_reach").observation_size)) * 2.0


def test_a_copy_without_checkpoints_exports_its_policy_again(runs, tmp_path):
    _, run, copy = runs
    copy = RunDir(shutil.copytree(copy.root, tmp_path / "run"))
    copy.policy.unlink()
    seed = trainer.export_run(copy)
    original, again = mjx_harvest.load_policy(run.policy), mjx_harvest.load_policy(copy.policy)
    np.testing.assert_allclose(again(some_obs()), original(some_obs()), rtol=1e-6, atol=1e-7)
    assert seed == policy_info(run.policy)["seed"] == policy_info(copy.policy)["seed"]
    assert not np.allclose(original(some_obs())[0], original(some_obs())[1])  # a policy that reads its input


def test_the_best_policy_is_rebuilt_from_its_own_weights(runs):
    _, run, _ = runs
    act, weights = trainer.rebuilt_inference(run.best_policy)
    np.testing.assert_allclose(act(weights, some_obs()), mjx_harvest.load_policy(run.best_policy)(some_obs()),
                               rtol=1e-6, atol=1e-7)


def test_a_copy_exports_no_seed_but_the_weights_one(runs):
    _, run, copy = runs
    other = 1 - policy_info(run.policy)["seed"]
    with pytest.raises(ValueError, match=f"exported weights are seed {1 - other}'s, not seed {other}'s"):
        trainer.export_run(copy, seed=other)


def test_a_run_directory_plays_from_its_weights_as_its_artifact_does(runs):
    """A run directory's policy takes its weights as inputs; a copy of the run shares its
    program; the exported file plays as exported, its weights inside."""
    _, run, copy = runs
    from_weights = policies.resolve("point_reach", str(run.root), None)
    exported = policies.resolve("point_reach", str(run.policy), None)
    assert from_weights.weights is not None and exported.weights is None
    assert from_weights.program == policies.resolve("point_reach", str(copy.root), None).program != exported.program
    state = type("State", (), {"obs": some_obs()})
    np.testing.assert_allclose(from_weights.policy(state), exported.policy(state), rtol=1e-6, atol=1e-7)


def test_eval_plays_an_artifact_this_jax_cannot_read_from_its_weights(runs, monkeypatch):
    _, run, copy = runs

    def too_new(path):
        raise ArtifactTooNew(f"this jax cannot read the program in {path}")

    expected = mjx_harvest.load_policy(run.policy)(some_obs())
    monkeypatch.setattr(policies, "load_policy", too_new)
    with pytest.warns(UserWarning, match="rebuilt from policy.weights.msgpack"):
        played = policies.resolve("point_reach", f"copy={copy.policy}", None)
    state = type("State", (), {"obs": some_obs()})
    np.testing.assert_allclose(played.policy(state), expected, rtol=1e-6, atol=1e-7)
    assert played.name == "copy"
    weights_path(copy.policy).rename(copy.root / "elsewhere.msgpack")
    try:
        with pytest.raises(ArtifactTooNew, match="cannot read"):
            policies.resolve("point_reach", str(copy.root), None)
    finally:
        (copy.root / "elsewhere.msgpack").rename(weights_path(copy.policy))


def test_a_warm_start_from_the_weights_is_the_one_from_the_checkpoint(runs):
    algo, run, copy = runs
    starts = []
    for source in (run, copy):
        spec = RunSpec.new("point_reach", algo, SMALL[algo], {}, seeds=2, init_from=str(source.root))
        starts.append(trainer.learned_fields(algo, warm_started(spec, fresh_state(spec))))
    assert_tree_equal(starts[0], starts[1])


def test_a_copy_without_weights_or_checkpoints_is_an_error(runs, tmp_path):
    _, run, _ = runs
    bare = RunDir(tmp_path / "bare")
    shutil.copytree(run.root, bare.root, ignore=shutil.ignore_patterns("checkpoints", "*.msgpack"))
    with pytest.raises(CheckpointError, match="neither a checkpoint nor exported weights"):
        trainer.export_run(bare)


def test_weights_that_do_not_fit_or_are_no_weights_are_named(runs, tmp_path):
    algo, run, _ = runs
    wider = spec_of(algo, {**SMALL[algo], "hidden": (8, 8)})
    _, chunked = trainer.build_run(wider)
    with pytest.raises(ValueError, match="do not fit the run's config.json"):
        trainer.weights_state(wider, chunked, weights_path(run.policy))
    like = trainer.learned_fields(algo, jax.eval_shape(chunked.init, trainer.seed_keys(wider)[0]))
    garbage = tmp_path / "garbage.msgpack"
    garbage.write_bytes(b"\x00not msgpack")
    with pytest.raises(ValueError, match="does not hold this run's learned weights"):
        load_weights(garbage, like)
    with pytest.raises(FileNotFoundError, match="no policy weights at"):
        load_weights(tmp_path / "absent.msgpack", like)


def test_weights_round_trip_exactly(tmp_path):
    learned = {"obs_stats": {"count": np.float32(3.0), "mean": np.arange(3, dtype=np.float32)},
               "params": [np.ones((2, 4), np.float32), np.full((4,), -0.5, np.float32)]}
    save_weights(tmp_path / "w.msgpack", learned)
    like = jax.tree.map(lambda x: jax.ShapeDtypeStruct(np.shape(x), np.asarray(x).dtype), learned)
    assert_tree_equal(load_weights(tmp_path / "w.msgpack", like), learned)


def test_eval_plays_policies_of_one_architecture_alone_and_nudged_from_one_trace(runs, monkeypatch):
    """A run and its copy, each alone and nudged: one trace of the steps program plays all
    four; alone, each scores as its exported artifact does in ``make_evaluate``."""
    _, run, copy = runs
    traces = []

    def counting(act):
        play = nudgeable(act)

        def counted(inputs, state):
            traces.append(1)
            return play(inputs, state)

        return counted

    monkeypatch.setattr(cli, "nudgeable", counting)
    env = mjx_harvest.make("point_reach")
    plays = [cli.Play(policies.resolve("point_reach", f"{name}={where.root}", None), env,
                      no_nudge(env.action_size)._replace(std=jnp.float32(std)))
             for where in (run, copy) for name, std in ((f"{where.root.name}", 0.0), (f"{where.root.name}_n", 0.5))]
    rows = cli._run_policies(plays, 8, 3, lambda totals: {"score": float(totals["score"].mean()),
                                                          "nan_action_episodes": 0})
    assert len(traces) == 1
    exported = mjx_harvest.load_policy(run.policy)
    expected = float(make_evaluate(env, lambda state: exported(state.obs), 8)(jax.random.PRNGKey(3))["score"].mean())
    assert rows[run.root.name]["score"] == pytest.approx(expected, rel=1e-5)
    assert rows[copy.root.name]["score"] == pytest.approx(expected, rel=1e-5)
    assert abs(rows[f"{run.root.name}_n"]["score"] - expected) > 1e-3 * abs(expected)
