"""Batched evaluation, whole and in segments, against hand-worked episode totals."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from trigger_env import TriggerConfig, TriggerEnv

from mjx_harvest.evaluate import evaluate_layouts, make_evaluate, make_segments, segment_length

EPISODES = 8


def _fire_at_own_step(state):
    """Episode i acts 1 from its (i+1)-th step on (obs is the steps done): it ends there, and
    would keep scoring 1 per step after its end if those steps counted."""
    return (state.obs[:, 0] >= jnp.arange(EPISODES))[:, None].astype(jnp.float32)


@pytest.mark.parametrize("episode_length, segments, expected", [(200, 20, 10), (1000, 20, 50), (10, 20, 1),
                                                               (51, 20, 1), (6, 3, 2)])
def test_segment_length_divides_the_episode(episode_length, segments, expected):
    assert segment_length(episode_length, segments) == expected


def _fire_from(delay, state):
    """``_fire_at_own_step`` ``delay`` steps later: episode i acts 1 from its (i+1+delay)-th step on."""
    return (state.obs[:, 0] >= jnp.arange(EPISODES) + delay)[:, None].astype(jnp.float32)


@pytest.mark.parametrize("segments", [1, 3, 4])
def test_segments_give_the_whole_evaluation(segments):
    """Episode lengths 6: episodes 0-5 end by the trigger at steps 1-6 (score 1, hit 1),
    episodes 6 and 7 by the time limit (0, 0); whole or in 1, 3 (2 steps) or 4 (6 x 1 step)
    pieces."""
    env = TriggerEnv(TriggerConfig(episode_steps=6))
    key = jax.random.PRNGKey(0)
    whole = jax.jit(make_evaluate(env, _fire_at_own_step, EPISODES))(key)
    pieces = make_segments(env, _fire_from, EPISODES, segments)
    assert pieces.count * pieces.steps_per_segment == 6
    played = pieces.start(key)
    for _ in range(pieces.count):
        played = pieces.advance(played, 0)
    expected = np.array([1, 1, 1, 1, 1, 1, 0, 0], np.float32)
    for totals in (whole, played.totals):
        np.testing.assert_array_equal(totals["score"], expected)
        np.testing.assert_array_equal(totals["hit"], expected)
    np.testing.assert_array_equal(played.live, np.zeros(EPISODES))


def test_one_compiled_advance_plays_the_policy_with_each_of_its_inputs():
    """The policy's inputs are the program's: delay 0 ends episodes 0-5 by the trigger, delay
    2 (a trigger two steps later) only episodes 0-3, both from one trace of the advance."""
    env = TriggerEnv(TriggerConfig(episode_steps=6))
    traces = []

    def counted(delay, state):
        traces.append(1)
        return _fire_from(delay, state)

    pieces = make_segments(env, counted, EPISODES, segments=3)
    advance = jax.jit(pieces.advance)
    for delay, ended in ((0, 6), (2, 4)):
        played = pieces.start(jax.random.PRNGKey(0))
        for _ in range(pieces.count):
            played = advance(played, jnp.int32(delay))
        np.testing.assert_array_equal(played.totals["hit"], np.arange(EPISODES) < ended)
    assert len(traces) == 1


def _fire_at_key_step(state):
    """Each episode acts 1 from step (its key's last word mod 5) on: its score and length
    depend on its key alone."""
    fire_from = (state.info["key"][:, -1] % 5).astype(jnp.float32)
    return (state.obs[:, 0] >= fire_from)[:, None].astype(jnp.float32)


def test_evaluate_layouts_plays_the_layouts_of_its_keys():
    """The keys make_evaluate splits give its totals; any pick of them, repeats included,
    gives those episodes' totals."""
    env = TriggerEnv(TriggerConfig(episode_steps=3))
    key = jax.random.PRNGKey(3)
    whole = jax.jit(make_evaluate(env, _fire_at_key_step, EPISODES))(key)
    keys = jax.random.split(key, EPISODES)
    assert len(set(np.asarray(whole["score"]).tolist())) == 2  # both endings occur
    same = evaluate_layouts(env, _fire_at_key_step, keys)
    pick = np.array([5, 0, 5, 7])
    picked = evaluate_layouts(env, _fire_at_key_step, keys[pick])
    for name in whole:
        np.testing.assert_array_equal(same[name], whole[name])
        np.testing.assert_array_equal(picked[name], np.asarray(whole[name])[pick])
