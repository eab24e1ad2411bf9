"""A brax ``envs.Env`` over any mjx_harvest env, so that brax's own trainers run our tasks.

brax's trainers wrap the env they are given in ``VmapWrapper``, ``EpisodeWrapper`` (their
``episode_length``) and ``AutoResetWrapper`` (``brax.envs.training.wrap``). The adapter is
therefore one unbatched env without a time limit of its own, in brax's terms:

- ``pipeline_state`` is our whole ``State`` (physics data, info with its PRNG key and step
  count, params); brax's wrappers keep their own ``steps`` and ``truncation`` in the brax
  state's ``info``, apart from ours.
- ``done`` is our *termination* only, ``done * (1 - truncated)`` (harvest: success or
  collision). Train with ``episode_length=adapter.episode_length`` and brax's
  ``EpisodeWrapper`` ends every episode at the step where ours ends at its time limit, and
  sets ``info['truncation']`` exactly where our ``info['truncated']`` is 1, so brax
  bootstraps (SAC: masks) time limits as our learners do. The adapter also sets
  ``info['truncation']`` itself, for use without brax's wrappers.
- ``metrics`` are ours unchanged (harvest: ``success``, ``collision``, ``energy_j``,
  ``time_s``, ...), so brax's evaluator reports ``eval/episode_success`` (the mean over
  episodes of the episode's summed ``success``: the success rate) and so on.

brax's ``AutoResetWrapper`` restarts each env from that env's *first* state, so in brax's
training each of the ``num_envs`` envs replays one layout (its evaluation resets with fresh
keys); our ``AutoReset`` draws a new episode each time. That is brax's default, kept as is;
``wrap_fresh_episodes``, given to a brax trainer as its ``wrap_env_fn``, restarts each env
from a new episode instead, as ours do.
"""

import jax
import jax.numpy as jnp
from brax.envs.base import Env as BraxEnv
from brax.envs.base import State as BraxState
from brax.envs.base import Wrapper
from brax.envs.wrappers.training import EpisodeWrapper, VmapWrapper

from mjx_harvest.env import Env, State


class BraxAdapter(BraxEnv):
    """Presents ``env`` (one episode, no batch axis) through brax's env interface."""

    def __init__(self, env: Env):
        if env.num_agents != 1:
            raise ValueError(f"brax's trainers are single-agent; the env has num_agents={env.num_agents}")
        self.env = env

    def reset(self, rng: jax.Array) -> BraxState:
        """A fresh episode of ``env`` from PRNG key ``rng`` (``env.reset(rng)``)."""
        return self._brax_state(self.env.reset(rng), {}, {})

    def step(self, state: BraxState, action: jax.Array) -> BraxState:
        """``env.step`` of the wrapped state under ``action`` [act] in [-1, 1]."""
        return self._brax_state(self.env.step(state.pipeline_state, action), state.metrics, state.info)

    @staticmethod
    def _brax_state(ours: State, metrics: dict, info: dict) -> BraxState:
        """The brax state of ``ours``: our metrics over the entries brax's wrappers added to
        ``metrics`` (its evaluator adds ``reward``; the keys must stay the same from step to
        step), brax's ``info`` entries kept and its ``truncation`` [] set to our ``truncated``."""
        truncated = ours.info["truncated"]
        return BraxState(pipeline_state=ours, obs=ours.obs, reward=ours.reward, done=ours.done * (1.0 - truncated),
                         metrics={**metrics, **ours.metrics}, info={**info, "truncation": truncated})

    @property
    def observation_size(self) -> int:
        return self.env.observation_size

    @property
    def action_size(self) -> int:
        return self.env.action_size

    @property
    def episode_length(self) -> int:
        """Agent steps in a full episode: pass it to brax's trainers as ``episode_length``."""
        return self.env.episode_length

    @property
    def backend(self) -> str:
        """brax's name for the physics pipeline; our tasks run their own (MJX or pure JAX),
        and brax's trainers do not read it."""
        return "mjx"


class FreshAutoResetWrapper(Wrapper):
    """brax's ``AutoResetWrapper``, except that an env whose episode is done restarts from a
    new episode, drawn with that env's own PRNG key (``info['reset_key']`` [batch, 2], split
    at every step), rather than from the first state it was reset to."""

    def reset(self, rng: jax.Array) -> BraxState:
        """``rng`` [batch, 2]: one key per env."""
        state = self.env.reset(rng)
        return state.replace(info={**state.info, "reset_key": rng})

    def step(self, state: BraxState, action: jax.Array) -> BraxState:
        info = dict(state.info)
        if "steps" in info:
            info["steps"] = jnp.where(state.done, jnp.zeros_like(info["steps"]), info["steps"])
        state = self.env.step(state.replace(done=jnp.zeros_like(state.done), info=info), action)
        keys = jax.vmap(jax.random.split)(state.info["reset_key"])  # [batch, 2, 2]
        fresh = self.env.reset(keys[:, 0])

        def where_done(new: jax.Array, old: jax.Array) -> jax.Array:
            return jnp.where(jnp.reshape(state.done, state.done.shape + (1,) * (old.ndim - 1)), new, old)

        return state.replace(pipeline_state=jax.tree.map(where_done, fresh.pipeline_state, state.pipeline_state),
                             obs=jax.tree.map(where_done, fresh.obs, state.obs),
                             info={**state.info, "reset_key": keys[:, 1]})


def wrap_fresh_episodes(env: BraxEnv, episode_length: int = 1000, action_repeat: int = 1,
                        randomization_fn=None) -> Wrapper:
    """``brax.envs.training.wrap`` with ``FreshAutoResetWrapper`` in place of its
    ``AutoResetWrapper``: pass it to brax's trainers as ``wrap_env_fn``."""
    if randomization_fn is not None:
        raise ValueError("wrap_fresh_episodes does not randomise the system: leave randomization_fn unset")
    return FreshAutoResetWrapper(EpisodeWrapper(VmapWrapper(env), episode_length, action_repeat))
