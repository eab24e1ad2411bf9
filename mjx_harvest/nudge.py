"""A late nudge: Gaussian noise added to a deterministic policy's actions from some time into
the episode on, a rule beside the policy (beyond the papers) that frees an arm a leaf holds.

    mjx-harvest eval harvest --policy runs/harvest_ppo --nudge-std 0.15 --nudge-after-s 3 --nudge-dims null
"""

import functools
from typing import Any, Callable, Literal, NamedTuple

import jax
import jax.numpy as jnp

from mjx_harvest.env import State

NudgeDims = Literal["all", "target", "null"]

HARVEST_NUDGE_DIMS = {"all": slice(None), "target": slice(0, 3), "null": slice(3, None)}
"""The harvest action's components ``[x_desired (3), tau_null (7)]`` by nudge name."""


class Nudge(NamedTuple):
    """A nudge's settings as arrays, inputs of the program that plays it, so that one compiled
    program plays a policy alone (``std`` 0) and nudged: ``std`` [] in action units,
    ``after_steps`` [] the agent step it starts at, ``mask`` [act] 1 on the nudged components,
    0 elsewhere."""

    std: jax.Array
    after_steps: jax.Array
    mask: jax.Array


def nudged(act: Callable[[State], jax.Array], noise_std: float | jax.Array, after_steps: int | jax.Array = 0,
           mask: jax.Array | None = None) -> Callable[[State], jax.Array]:
    """The batched policy ``act(state) + noise_std * N(0, 1)``, clipped to [-1, 1], the noise
    from agent step ``after_steps`` of the episode on (before it, ``act`` alone) and on the
    action components where ``mask`` [act] is 1 only (None: all; the others as ``act`` gives
    them); the noise of episode i at step t is drawn from its env key, i and t (for all
    components, whichever ``mask`` keeps), so repeats of one layout at different batch
    positions get different noise. The settings may be traced."""

    def policy(state: State) -> jax.Array:
        actions = act(state)
        keys = jax.vmap(lambda k, i, t: jax.random.fold_in(jax.random.fold_in(k, i), t))(
            state.info["key"], jnp.arange(actions.shape[0]), state.info["steps"])
        noise = jax.vmap(lambda k: jax.random.normal(k, actions.shape[1:]))(keys)
        late = (state.info["steps"] >= after_steps)[:, None]  # [batch, 1]
        chosen = jnp.ones(actions.shape[1:]) if mask is None else mask  # [act]
        return jnp.clip(actions + noise_std * noise * late * chosen, -1.0, 1.0)

    return policy


def nudgeable(act: Callable[[Any, State], jax.Array]) -> Callable[[tuple[Any, Nudge], State], jax.Array]:
    """``play((weights, nudge), state)``: the batched ``act(weights, state)`` ``nudged`` by the
    ``Nudge`` ``nudge``; both are the program's inputs, so that one compiled program plays
    every policy of ``act``'s architecture, alone and nudged."""

    def play(inputs: tuple[Any, Nudge], state: State) -> jax.Array:
        weights, nudge = inputs
        return nudged(functools.partial(act, weights), nudge.std, nudge.after_steps, nudge.mask)(state)

    return play


def no_nudge(action_size: int) -> Nudge:
    """The ``Nudge`` that leaves a policy's ``action_size`` components as they are (std 0)."""
    return Nudge(jnp.float32(0.0), jnp.int32(0), jnp.ones(action_size))


def make_nudge(task: str, config, action_size: int, std: float = 0.0, after_s: float = 0.0,
               dims: NudgeDims = "all") -> Nudge:
    """The ``Nudge`` of noise ``std`` from ``after_s`` [s] on, on ``dims``, checked against
    ``task``'s ``config`` (``nudge_after_steps``, ``nudge_components``)."""
    mask = jnp.zeros(action_size).at[nudge_components(task, config, dims)].set(1.0)
    return Nudge(jnp.float32(std), jnp.int32(nudge_after_steps(config, after_s)), mask)


def nudge_components(task: str, config, dims: NudgeDims) -> slice:
    """The action components ``dims`` names for ``task`` with ``config``; ValueError naming
    the choices where the task has no such components (only harvest has target and null;
    null needs a harvest config with null-space torques)."""
    if dims == "all":
        return slice(None)
    if task != "harvest":
        raise ValueError(f"--nudge-dims {dims} names harvest's action components; for {task} use all")
    if dims == "null" and not config.null_space:
        raise ValueError("--nudge-dims null needs a policy with null-space torques; this one acts with x_desired only")
    return HARVEST_NUDGE_DIMS[dims]


def nudge_after_steps(config, after_s: float) -> int:
    """``after_s`` [s] into the episode as agent steps (to the nearest); ValueError outside
    [0, episode_s)."""
    if not 0 <= after_s < config.episode_s:
        raise ValueError(f"--nudge-after-s must lie in [0, {config.episode_s:g}) s, the episode, got {after_s}")
    return round(after_s / config.control_dt_s)
