"""The env API shared by every task.

An env is built once on the host (MJCF parsed, ids resolved to numpy) and then offers two
pure functions, ``reset(key, params) -> State`` and ``step(state, action) -> State``, that
never mutate the env and can be ``jit``ted and ``vmap``ped by the caller. What is static
(shapes, counts, episode lengths) lives in a frozen config; what one may sweep or randomise
(reward weights, gains) lives in ``State.params`` as traced arrays, so a sweep is a ``vmap``
over ``reset``'s ``params``.

Multi-agent tasks keep a leading agent axis: ``obs`` is ``[agents, obs]``, ``reward``
``[agents]`` and actions ``[agents, act]``; single-agent tasks have ``num_agents == 1`` and
drop the axis.
"""

import abc
from typing import Any

import jax
from flax import struct

# (offset, count, size) per set of like items in an observation (Env.observation_sets)
ObservationSets = tuple[tuple[int, int, int], ...]
# (name, size) per part of an observation, in order (Env.observation_blocks)
ObservationBlocks = tuple[tuple[str, int], ...]


@struct.dataclass
class State:
    """One env's state after ``reset`` or ``step``.

    Attributes:
      data: physics state (``mjx.Data`` for MJX tasks).
      obs: [obs] (or [agents, obs]) observation.
      reward: [] (or [agents]) reward of the last step.
      done: [] float, 1.0 when the episode has ended (termination or time limit).
      metrics: named [] arrays of the last step, every raw reward term among them.
      info: task bookkeeping; every env keeps ``key`` (its PRNG key) and ``truncated`` ([]
        float, 1.0 when the episode ended at its time limit rather than terminating).
      params: traced task parameters (reward weights, gains) the episode runs with.
    """

    data: Any
    obs: jax.Array
    reward: jax.Array
    done: jax.Array
    metrics: dict[str, jax.Array]
    info: dict[str, Any]
    params: Any


class Env(abc.ABC):
    """Base of every task: a frozen ``config`` and the pure ``reset`` / ``step`` pair."""

    def __init__(self, config: Any):
        self.config = config

    @abc.abstractmethod
    def default_params(self) -> Any:
        """The traced parameters an episode runs with when ``reset`` is given none."""

    @abc.abstractmethod
    def reset(self, key: jax.Array, params: Any = None) -> State:
        """A fresh episode from PRNG ``key`` (params default to ``default_params()``)."""

    @abc.abstractmethod
    def step(self, state: State, action: jax.Array) -> State:
        """Applies ``action`` ([act] in [-1, 1], or [agents, act]) for one agent period."""

    @property
    @abc.abstractmethod
    def observation_size(self) -> int:
        """Length of one agent's observation vector."""

    @property
    @abc.abstractmethod
    def action_size(self) -> int:
        """Length of one agent's action vector."""

    @property
    def num_agents(self) -> int:
        """Number of agents; 1 means no agent axis."""
        return 1

    @property
    def observation_blocks(self) -> ObservationBlocks:
        """``(name, size)`` of each part of the observation, in order, the sizes summing to
        ``observation_size``: what a warm start (``warm_start``) matches a source run's inputs
        by when a config adds parts. One part by default."""
        return (("observation", self.observation_size),)

    @property
    def observation_sets(self) -> ObservationSets:
        """``(offset, count, size)`` for each set of like items in the observation: ``count``
        items of ``size`` numbers one after another from ``offset``, in no order that
        matters (what a learner's set encoder pools over). No sets by default."""
        return ()

    def guide_action(self, state: State) -> jax.Array:
        """[act] in [-1, 1]: the task's scripted controller's action for one (unbatched)
        ``state``, which an off-policy learner's guided envs follow (SAC's ``guide_envs``).
        Tasks without one raise ``NotImplementedError``."""
        raise NotImplementedError(f"{type(self).__name__} has no scripted controller to guide training: "
                                  "set guide_envs=0")

    @property
    @abc.abstractmethod
    def episode_length(self) -> int:
        """Most agent steps in an episode."""
