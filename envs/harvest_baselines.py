"""The harvest paper's baselines (Table I) as batched policies with their parameters.

- ``osc``: the OSC straight to the fruit: ``x_desired`` = the fruit, ``tau_null = 0``.
- ``gravity``: ``tau = g(q)``: OSC gains kp = kd = 0 and ``tau_null = 0`` leave exactly the
  gravity compensation, so the arm holds still and never harvests.

``approach_policy`` (not in the paper) is a scripted family for probing the scene: the OSC
first aims at a point beside the fruit, then at the fruit (``benchmarks/harvest_approaches.py``).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mjx_harvest.env import State


class Baseline(NamedTuple):
    """A policy and the parameter overrides (HarvestParams field -> value) it runs with."""

    policy: object
    param_overrides: dict


def zero_action(action_size: int):
    """A batched policy that always acts 0 (target the fruit, no null-space torque)."""

    def policy(state: State) -> jax.Array:
        return jnp.zeros((state.obs.shape[0], action_size))

    return policy


def baselines(env) -> dict[str, Baseline]:
    """The baselines of ``env`` (a harvest env) by name; they share one policy, so one
    compiled evaluation serves both."""
    zero = zero_action(env.action_size)
    return {
        "osc": Baseline(zero, {}),
        "gravity": Baseline(zero, {"kp": 0.0, "kd": 0.0}),
    }


def approach_policy(action_size: int, offset: jax.Array, approach_steps: int):
    """A batched policy that aims the OSC at ``fruit + offset * target_offset_m`` for the
    first ``approach_steps`` agent steps of an episode, then at the fruit; ``tau_null = 0``.

    ``offset`` [3] in [-1, 1] (world axes) may be traced, so one compiled program serves
    many offsets under ``jax.vmap``; ``offset = 0`` is the ``osc`` baseline.
    """

    def policy(state: State) -> jax.Array:
        early = (state.info["steps"] < approach_steps)[:, None]  # [batch, 1]
        aim = jnp.where(early, jnp.asarray(offset, jnp.float32), 0.0)  # [batch, 3]
        return jnp.concatenate([aim, jnp.zeros((aim.shape[0], action_size - 3))], axis=1)

    return policy
