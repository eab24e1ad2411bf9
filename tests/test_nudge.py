"""mjx_harvest.nudge: noise on a policy's actions from some agent step on, per component,
against the policy's own actions on a pure-JAX test env."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from trigger_env import TriggerConfig, TriggerEnv

from mjx_harvest.envs.harvest import HarvestConfig
from mjx_harvest.nudge import make_nudge, no_nudge, nudge_after_steps, nudge_components, nudged, nudgeable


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

def test_a_nudge_on_some_components_leaves_the_others():
    """Noise on component 1 only: component 0 stays the policy's 0.5, component 1 gets the
    same noise as a nudge on every component (drawn from the same key, index and step)."""
    state = _reset_batch(jax.random.split(jax.random.PRNGKey(2), 3))
    some = np.asarray(nudged(_half, 0.3, mask=jnp.array([0.0, 1.0]))(state))
    every = np.asarray(nudged(_half, 0.3)(state))
    np.testing.assert_array_equal(some[:, 0], np.full(3, 0.5))
    np.testing.assert_array_equal(some[:, 1], every[:, 1])
    assert not np.allclose(every[:, 1], 0.5)


def test_a_nudge_given_as_inputs_plays_as_its_settings_do():
    """``nudgeable``'s (weights, Nudge) inputs, harvest's ten action components: std 0 leaves
    the policy's actions; std 0.3 from 3 s (agent step 6) on tau_null gives ``nudged``'s actions
    with those settings at step 7 and none at step 5; one trace plays them all."""
    state = _reset_batch(jax.random.split(jax.random.PRNGKey(3), 3))
    traces = []

    def scaled(weight, state):
        return jnp.full((state.obs.shape[0], 10), weight)

    def counted(weight, state):
        traces.append(1)
        return scaled(weight, state)

    play = jax.jit(nudgeable(counted))
    harvest = HarvestConfig()
    late = make_nudge("harvest", harvest, 10, std=0.3, after_s=3.0, dims="null")
    on_null = jnp.array([0.0] * 3 + [1.0] * 7)
    for step, noisy in ((5, False), (7, True)):
        at = state.replace(info={**state.info, "steps": jnp.full((3,), step, jnp.int32)})
        alone = np.full((3, 10), 0.5)
        expected = nudged(lambda s: scaled(0.5, s), 0.3, 6, on_null)(at) if noisy else alone
        np.testing.assert_array_equal(play((0.5, no_nudge(10)), at), alone)
        np.testing.assert_allclose(play((0.5, late), at), expected, rtol=1e-6)
    np.testing.assert_array_equal(play((0.5, late), at)[:, :3], np.full((3, 3), 0.5))
    assert not np.allclose(play((0.5, late), at), 0.5)
    assert len(traces) == 1


def test_nudge_settings_are_checked_against_the_task():
    harvest = HarvestConfig()
    assert nudge_components("harvest", harvest, "null") == slice(3, None)
    assert nudge_components("ball_balance", None, "all") == slice(None)
    assert nudge_after_steps(harvest, 3.0) == 6  # agent steps of 0.5 s
    with pytest.raises(ValueError, match="for ball_balance use all"):
        nudge_components("ball_balance", None, "null")
    with pytest.raises(ValueError, match="null-space torques"):
        nudge_components("harvest", HarvestConfig(null_space=False), "null")
    with pytest.raises(ValueError, match=r"must lie in \[0, 10\) s"):
        nudge_after_steps(harvest, 10.0)
