"""A tiny test env whose episodes end when the policy says so."""

import dataclasses

import jax.numpy as jnp

from mjx_harvest.config import TaskConfig
from mjx_harvest.env import Env, State


@dataclasses.dataclass(frozen=True)
class TriggerConfig(TaskConfig):
    episode_steps: int = 3


class TriggerEnv(Env):
    """Terminates when action[0] > 0.5, else truncates after ``episode_steps`` steps (like
    harvest: a termination in the last step is no truncation). Observation: [step count]."""

    def default_params(self):
        return jnp.zeros(())

    observation_size = property(lambda self: 1)
    action_size = property(lambda self: 1)
    episode_length = property(lambda self: self.config.episode_steps)

    def reset(self, key, params=None):
        zero = jnp.zeros(())
        info = {"key": key, "steps": jnp.zeros((), jnp.int32), "truncated": zero}
        return State(data=zero, obs=jnp.zeros(1), reward=zero, done=zero, metrics={"hit": zero}, info=info,
                     params=self.default_params() if params is None else params)

    def step(self, state, action):
        steps = state.info["steps"] + 1
        hit = (action[0] > 0.5).astype(jnp.float32)
        truncated = (steps >= self.config.episode_steps) * (1.0 - hit)
        return state.replace(obs=steps.astype(jnp.float32)[None], reward=action[0], done=jnp.maximum(hit, truncated),
                             metrics={"hit": hit}, info={**state.info, "steps": steps, "truncated": truncated})
