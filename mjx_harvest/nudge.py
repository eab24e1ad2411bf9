"""A late nudge: Gaussian noise added to a deterministic policy's actions from some time into
the episode on, a rule beside the policy (beyond the papers) that frees an arm a leaf holds.

    mjx-harvest eval harvest --policy runs/harvest_ppo --nudge-std 0.15 --nudge-after-s 3 --nudge-dims null
"""

from typing import Callable, Literal

import jax
import jax.numpy as jnp

from mjx_harvest.env import State

NudgeDims = Literal["all", "target", "null"]

HARVEST_NUDGE_DIMS = {"all": slice(None), "target": slice(0, 3), "null": slice(3, None)}
"""The harvest action's components ``[x_desired (3), tau_null (7)]`` by nudge name."""


def nudged(act: Callable[[State], jax.Array], noise_std: float, after_steps: int = 0,
           dims: slice = slice(None)) -> Callable[[State], jax.Array]:
    """The batched policy ``act(state) + noise_std * N(0, 1)``, clipped to [-1, 1], the noise
    from agent step ``after_steps`` of the episode on (before it, ``act`` alone) and on the
    action components ``dims`` only (the others as ``act`` gives them); the noise of
    episode i at step t is drawn from its env key, i and t (for all components, whichever
    ``dims`` keeps), so repeats of one layout at different batch positions get different
    noise."""

    def policy(state: State) -> jax.Array:
        actions = act(state)
        keys = jax.vmap(lambda k, i, t: jax.random.fold_in(jax.random.fold_in(k, i), t))(
            state.info["key"], jnp.arange(actions.shape[0]), state.info["steps"])
        noise = jax.vmap(lambda k: jax.random.normal(k, actions.shape[1:]))(keys)
        late = (state.info["steps"] >= after_steps)[:, None]  # [batch, 1]
        chosen = jnp.zeros(actions.shape[1:]).at[dims].set(1.0)  # [action]
        return jnp.clip(actions + noise_std * noise * late * chosen, -1.0, 1.0)

    return policy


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
