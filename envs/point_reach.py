"""``point_reach``: a cheap pure-JAX task (no MJX) for testing learners on the CPU.

A point in the plane moves with velocity ``action * max_speed`` [m/s] toward a random goal.
Observation [4]: position (2) and goal (2) [m], with ``observe_distance=True`` a fifth, the
distance to the goal [m] (a config that appends inputs, as harvest's ``observe_obstacles``
does, for tests of warm starts across observation sizes); action [2] in [-1, 1]; reward per step
``-distance`` to the goal [m]; the episode lasts ``episode_steps`` steps (no early end).
A good policy heads straight for the goal and stays there (``guide_action``): with the
defaults its return is about -4, a random policy's about -50.
"""

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from mjx_harvest import registry
from mjx_harvest.config import TaskConfig, require
from mjx_harvest.env import Env, ObservationBlocks, State


@dataclasses.dataclass(frozen=True)
class PointReachConfig(TaskConfig):
    """Static settings of ``point_reach``."""

    episode_steps: int = 50
    dt_s: float = 0.1
    max_speed: float = 1.0
    arena_m: float = 1.0
    observe_distance: bool = False

    def check(self) -> None:
        require(self.episode_steps >= 1, "episode_steps", ">= 1", self.episode_steps)
        for name in ("dt_s", "max_speed", "arena_m"):
            require(getattr(self, name) > 0, name, "> 0", getattr(self, name))


@struct.dataclass
class PointReachParams:
    """Traced parameters: the speed at full action [m/s]."""

    max_speed: jax.Array


class PointReachEnv(Env):
    """See the module docstring."""

    def default_params(self) -> PointReachParams:
        return PointReachParams(max_speed=jnp.asarray(self.config.max_speed, jnp.float32))

    @property
    def observation_blocks(self) -> ObservationBlocks:
        return (("position_goal", 4),) + ((("distance", 1),) if self.config.observe_distance else ())

    @property
    def observation_size(self) -> int:
        return sum(size for _, size in self.observation_blocks)

    @property
    def action_size(self) -> int:
        return 2

    @property
    def episode_length(self) -> int:
        return self.config.episode_steps

    def reset(self, key: jax.Array, params: PointReachParams | None = None) -> State:
        params = self.default_params() if params is None else params
        key, k_pos, k_goal = jax.random.split(key, 3)
        a = self.config.arena_m
        position = jax.random.uniform(k_pos, (2,), minval=-a, maxval=a)
        goal = jax.random.uniform(k_goal, (2,), minval=-a, maxval=a)
        zero = jnp.zeros(())
        info = {"key": key, "goal": goal, "steps": jnp.zeros((), jnp.int32), "truncated": zero}
        return State(data=position, obs=self._observe(position, goal), reward=zero, done=zero,
                     metrics={"distance_m": jnp.linalg.norm(goal - position)}, info=info, params=params)

    def _observe(self, position: jax.Array, goal: jax.Array) -> jax.Array:
        distance = [jnp.linalg.norm(goal - position)[None]] if self.config.observe_distance else []
        return jnp.concatenate([position, goal] + distance)

    def guide_action(self, state: State) -> jax.Array:
        """[2] straight for the goal, arriving within a step where it can."""
        reach = state.params.max_speed * self.config.dt_s
        return jnp.clip((state.info["goal"] - state.data) / reach, -1.0, 1.0)

    def step(self, state: State, action: jax.Array) -> State:
        action = jnp.clip(jnp.nan_to_num(action), -1.0, 1.0)
        goal = state.info["goal"]
        position = state.data + action * state.params.max_speed * self.config.dt_s
        distance = jnp.linalg.norm(goal - position)
        steps = state.info["steps"] + 1
        truncated = (steps >= self.config.episode_steps).astype(jnp.float32)
        return state.replace(data=position, obs=self._observe(position, goal), reward=-distance,
                             done=truncated, metrics={"distance_m": distance},
                             info={**state.info, "steps": steps, "truncated": truncated})


registry.register("point_reach", PointReachEnv, PointReachConfig)
