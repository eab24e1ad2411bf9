"""Wrappers on a toy env (no MJX): episode limit, auto-reset and batching."""

import jax
import jax.numpy as jnp
import numpy as np

from mjx_harvest.env import Env, State
from mjx_harvest.wrappers import AutoReset, Batched, EpisodeLimit


class Walk(Env):
    """A point on a line: obs [position, start]; done when |position| >= 5; 100-step limit."""

    def __init__(self):
        super().__init__(config=None)

    def default_params(self):
        return jnp.ones(())  # step size

    def reset(self, key, params=None):
        params = self.default_params() if params is None else params
        key, sub = jax.random.split(key)
        start = jax.random.uniform(sub, (), minval=-1.0, maxval=1.0)
        zero = jnp.zeros(())
        return State(data=start, obs=jnp.stack([start, start]), reward=zero, done=zero,
                     metrics={"moved": zero}, info={"key": key, "truncated": zero}, params=params)

    def step(self, state, action):
        position = state.data + state.params * action[0]
        done = (jnp.abs(position) >= 5).astype(jnp.float32)
        return state.replace(data=position, obs=jnp.stack([position, state.obs[1]]), reward=position,
                             done=done, metrics={"moved": jnp.abs(action[0])})

    observation_size = 2
    action_size = 1
    episode_length = 100
    observation_blocks = (("position", 1), ("start", 1))
    observation_sets = ((0, 2, 1),)


def test_episode_limit_truncates():
    env = EpisodeLimit(Walk(), 3)
    state = env.reset(jax.random.PRNGKey(0))
    dones = []
    for _ in range(3):
        state = env.step(state, jnp.zeros(1))
        dones.append(float(state.done))
    assert dones == [0.0, 0.0, 1.0] and float(state.info["truncated"]) == 1.0
    assert env.episode_length == 3


def test_auto_reset_starts_a_new_episode_and_keeps_the_final_obs():
    env = AutoReset(Walk())
    state = env.reset(jax.random.PRNGKey(1))
    start = float(state.obs[1])
    for _ in range(5):  # reaches +5 from a start in (-1, 1) within 5 or 6 steps of +1
        state = env.step(state, jnp.ones(1))
    if float(state.done) == 0:
        state = env.step(state, jnp.ones(1))
    assert float(state.done) == 1.0
    assert float(state.info["final_obs"][0]) >= 5  # the old episode's last observation
    assert abs(float(state.obs[0])) < 1 and float(state.obs[1]) != start  # a fresh start
    assert float(state.reward) >= 5  # the finished step's reward is kept


def test_wrappers_pass_on_the_named_parts_and_sets_of_the_observation():
    """A warm start and a set encoder read the observation's named parts and sets through the wrappers."""
    env = Batched(AutoReset(EpisodeLimit(Walk(), 3)), 4)
    assert env.observation_blocks == (("position", 1), ("start", 1))
    assert env.observation_sets == ((0, 2, 1),)


def test_batched_splits_keys_and_maps_params():
    env = Batched(Walk(), 4, batched_params=True)
    state = env.reset(jax.random.PRNGKey(2), jnp.array([0.0, 1.0, 2.0, 3.0]))
    assert state.obs.shape == (4, 2) and np.unique(np.asarray(state.obs[:, 1])).size == 4
    after = env.step(state, jnp.ones((4, 1)))
    np.testing.assert_allclose(after.data - state.data, [0.0, 1.0, 2.0, 3.0], atol=1e-6)


def test_auto_reset_keeps_the_time_limit_flag_of_the_ending_step():
    env = AutoReset(EpisodeLimit(Walk(), 2))
    state = env.reset(jax.random.PRNGKey(3))
    state = env.step(state, jnp.zeros(1))
    assert float(state.info["truncated"]) == 0.0
    state = env.step(state, jnp.zeros(1))
    assert float(state.done) == 1.0 and float(state.info["truncated"]) == 1.0
    assert int(state.info["limit_steps"]) == 0  # the new episode's counter
