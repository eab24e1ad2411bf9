"""Wrappers over the env API: episode limits, auto-reset and batching.

Each wrapper is itself an ``Env`` with pure ``reset`` / ``step``; stack them as
``batched(auto_reset(env), batch_size)`` (the batch outermost).
"""

from typing import Any

import jax
import jax.numpy as jnp

from mjx_harvest.env import Env, ObservationBlocks, ObservationSets, State


class Wrapper(Env):
    """Delegates everything to the wrapped env."""

    def __init__(self, env: Env):
        super().__init__(env.config)
        self.env = env

    def default_params(self) -> Any:
        return self.env.default_params()

    def reset(self, key: jax.Array, params: Any = None) -> State:
        return self.env.reset(key, params)

    def step(self, state: State, action: jax.Array) -> State:
        return self.env.step(state, action)

    def guide_action(self, state: State) -> jax.Array:
        return self.env.guide_action(state)

    @property
    def observation_size(self) -> int:
        return self.env.observation_size

    @property
    def action_size(self) -> int:
        return self.env.action_size

    @property
    def num_agents(self) -> int:
        return self.env.num_agents

    @property
    def observation_blocks(self) -> ObservationBlocks:
        return self.env.observation_blocks

    @property
    def observation_sets(self) -> ObservationSets:
        return self.env.observation_sets

    @property
    def episode_length(self) -> int:
        return self.env.episode_length

    @property
    def unwrapped(self) -> Env:
        """The innermost env."""
        return getattr(self.env, "unwrapped", self.env)


class EpisodeLimit(Wrapper):
    """Ends episodes after ``episode_length`` agent steps, marking ``info['truncated']``."""

    def __init__(self, env: Env, episode_length: int):
        if episode_length < 1:
            raise ValueError(f"episode_length must be >= 1, got {episode_length}")
        super().__init__(env)
        self._limit = episode_length

    @property
    def episode_length(self) -> int:
        return min(self._limit, self.env.episode_length)

    def reset(self, key: jax.Array, params: Any = None) -> State:
        state = self.env.reset(key, params)
        return state.replace(info={**state.info, "limit_steps": jnp.zeros((), jnp.int32)})

    def step(self, state: State, action: jax.Array) -> State:
        state = self.env.step(state, action)
        steps = state.info["limit_steps"] + 1
        over = (steps >= self._limit) & (state.done == 0)
        info = {
            **state.info,
            "limit_steps": steps,
            "truncated": jnp.maximum(state.info["truncated"], over.astype(jnp.float32)),
        }
        return state.replace(done=jnp.maximum(state.done, over.astype(jnp.float32)), info=info)


class AutoReset(Wrapper):
    """Starts a new episode (fresh PRNG key, same params) in the step after one ends.

    The step that ends an episode returns its reward, done, metrics and ``info['truncated']``
    as they are, with the new episode's data, observation and other info; the last
    observation of the old episode is kept in ``info['final_obs']`` for bootstrapping at
    time limits. Needs ``info['key']`` and ``info['truncated']``.
    """

    def reset(self, key: jax.Array, params: Any = None) -> State:
        state = self.env.reset(key, params)
        return state.replace(info={**state.info, "final_obs": state.obs})

    def step(self, state: State, action: jax.Array) -> State:
        state = self.env.step(state, action)
        key, reset_key = jax.random.split(state.info["key"])
        fresh = self.env.reset(reset_key, state.params)
        ended = state.done > 0
        pick = lambda new, old: jnp.where(ended, new, old)  # noqa: E731
        old_info = {k: v for k, v in state.info.items() if k != "final_obs"}
        info = {**jax.tree.map(pick, fresh.info, old_info), "key": key, "final_obs": state.obs,
                "truncated": state.info["truncated"]}
        return state.replace(
            data=jax.tree.map(pick, fresh.data, state.data),
            obs=pick(fresh.obs, state.obs),
            info=info,
        )


class Batched(Wrapper):
    """Runs ``batch_size`` envs side by side: every array gains a leading batch axis.

    ``reset(key, params)`` splits ``key`` into one key per env and shares ``params`` (a
    pytree of per-env params with a leading batch axis can be passed with
    ``batched_params=True`` instead, for sweeps).
    """

    def __init__(self, env: Env, batch_size: int, batched_params: bool = False):
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        super().__init__(env)
        self.batch_size = batch_size
        self._params_axis = 0 if batched_params else None

    def reset(self, key: jax.Array, params: Any = None) -> State:
        params = self.env.default_params() if params is None else params
        keys = jax.random.split(key, self.batch_size)
        return jax.vmap(self.env.reset, in_axes=(0, self._params_axis))(keys, params)

    def step(self, state: State, action: jax.Array) -> State:
        return jax.vmap(self.env.step)(state, action)


def training_env(env: Env, num_envs: int) -> Batched:
    """``num_envs`` copies of ``env`` side by side, each starting anew when it ends: what the
    learners step."""
    return Batched(AutoReset(env), num_envs)
