"""Batched evaluation: N episodes side by side, per-episode totals of every metric."""

from typing import Any, Callable

import jax
import jax.numpy as jnp

from mjx_harvest.env import Env, State
from mjx_harvest.wrappers import Batched

# A batched policy: state with a leading batch axis -> actions [batch, act] in [-1, 1].
Policy = Callable[[State], jax.Array]


def make_evaluate(
    env: Env, policy: Policy, num_episodes: int, on_step: Callable[[jax.Array], None] | None = None
) -> Callable[..., dict[str, jax.Array]]:
    """A pure ``evaluate(key, params=None)`` running ``num_episodes`` episodes at once.

    Returns per-episode arrays [num_episodes]: ``score`` (the return), and the sum over the
    episode of every metric the env reports. Steps after an episode ends are not counted.
    ``on_step(i)``, if given, is called from inside the compiled program after agent step i
    (through ``jax.debug.callback``), for progress bars.
    """
    batched = Batched(env, num_episodes)

    def evaluate(key: jax.Array, params: Any = None) -> dict[str, jax.Array]:
        state = batched.reset(key, params)
        totals = {"score": jnp.zeros(num_episodes), **{k: jnp.zeros(num_episodes) for k in state.metrics}}

        def one_step(carry, _):
            state, totals, live = carry
            state = batched.step(state, policy(state))
            new = {"score": state.reward, **state.metrics}
            totals = {k: totals[k] + live * new[k] for k in totals}
            if on_step is not None:
                jax.debug.callback(on_step, state.info["steps"][0])
            return (state, totals, live * (1.0 - state.done)), None

        carry = (state, totals, jnp.ones(num_episodes))
        (_, totals, _), _ = jax.lax.scan(one_step, carry, None, env.episode_length)
        return totals

    return evaluate
