"""benchmarks/harvest_near_misses.py: the nudged policy and the per-layout counts."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from trigger_env import TriggerConfig, TriggerEnv

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from harvest_near_misses import any_nudge, nudged, summarise_nudges  # noqa: E402


def _reset_batch(keys):
    env = TriggerEnv(TriggerConfig())
    return jax.vmap(env.reset, in_axes=(0, None))(keys, None)


def _half(state):
    return jnp.full((state.obs.shape[0], 2), 0.5)


def test_nudge_of_zero_is_the_policy_and_repeats_get_their_own_noise():
    """Four copies of one layout: std 0 leaves the actions; std 0.3 moves them by noise of
    about that size, different per copy, clipped to [-1, 1]."""
    state = _reset_batch(jnp.repeat(jax.random.PRNGKey(0)[None], 4, axis=0))
    np.testing.assert_array_equal(nudged(_half, 0.0)(state), np.full((4, 2), 0.5))
    actions = np.asarray(nudged(_half, 0.3)(state))
    assert len({tuple(row) for row in actions.round(6)}) == 4
    assert np.all(np.abs(actions) <= 1.0) and 0.05 < np.std(actions - 0.5) < 1.0
    wide = np.asarray(nudged(_half, 10.0)(state))
    assert np.all(np.abs(wide) <= 1.0) and np.any(np.abs(wide) == 1.0)


def test_a_late_nudge_leaves_the_steps_before_it():
    """Noise from agent step 2 on: none at steps 0 and 1, the same noise as an immediate
    nudge at step 2 (drawn from the same key, index and step)."""
    state = _reset_batch(jax.random.split(jax.random.PRNGKey(1), 3))
    for step, noisy in ((0, False), (1, False), (2, True), (5, True)):
        at = state.replace(info={**state.info, "steps": jnp.full((3,), step, jnp.int32)})
        late = np.asarray(nudged(_half, 0.3, after_steps=2)(at))
        now = np.asarray(nudged(_half, 0.3)(at))
        np.testing.assert_array_equal(late, now if noisy else np.full((3, 2), 0.5))
    assert not np.allclose(now, 0.5)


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


def test_a_nudge_on_some_components_leaves_the_others():
    """Noise on component 1 only: component 0 stays the policy's 0.5, component 1 gets the
    same noise as a nudge on every component (drawn from the same key, index and step)."""
    state = _reset_batch(jax.random.split(jax.random.PRNGKey(2), 3))
    some = np.asarray(nudged(_half, 0.3, dims=slice(1, None))(state))
    every = np.asarray(nudged(_half, 0.3)(state))
    np.testing.assert_array_equal(some[:, 0], np.full(3, 0.5))
    np.testing.assert_array_equal(some[:, 1], every[:, 1])
    assert not np.allclose(every[:, 1], 0.5)
