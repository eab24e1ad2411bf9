"""The harvest paper's baselines (Table I) as batched policies with their parameters.

- ``osc``: the OSC straight to the fruit: ``x_desired`` = the fruit, ``tau_null = 0``.
- ``gravity``: ``tau = g(q)``: OSC gains kp = kd = 0 and ``tau_null = 0`` leave exactly the
  gravity compensation, so the arm holds still and never harvests.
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
