"""Batched evaluation: N episodes side by side, per-episode totals of every metric.

``make_evaluate`` is the whole evaluation as one pure function, for use inside other
programs (a training run's evaluations). ``make_segments`` is the same evaluation cut into
a reset program and a program of a fixed number of agent steps, for a host loop that shows
progress between them: neither holds a host callback, so JAX's persistent compilation cache
keeps both; the reset program serves every policy of an env, and the steps program, whose
policy takes its arrays (weights, a nudge's settings) as inputs, every policy of one
architecture.
"""

import functools
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp

from mjx_harvest.env import Env, State
from mjx_harvest.wrappers import Batched

# A batched policy: state with a leading batch axis -> actions [batch, act] in [-1, 1].
Policy = Callable[[State], jax.Array]
# The same with its arrays as an input: (inputs, state) -> actions [batch, act].
PolicyOf = Callable[[Any, State], jax.Array]


class Progress(NamedTuple):
    """An evaluation under way: the batched ``state``, the per-episode ``totals``
    [num_episodes] so far and ``live`` [num_episodes], 1 until an episode has ended."""

    state: State
    totals: dict[str, jax.Array]
    live: jax.Array


class Segments(NamedTuple):
    """An evaluation in pieces: ``start(key, params)`` resets the episodes, ``advance(p,
    inputs)`` plays ``steps_per_segment`` agent steps of the policy with its ``inputs``,
    ``count`` advances end every episode; ``Progress.totals`` then holds ``make_evaluate``'s
    result."""

    start: Callable[[jax.Array, Any], Progress]
    advance: Callable[[Progress, Any], Progress]
    steps_per_segment: int
    count: int


def _start(batched: Batched, key: jax.Array, params: Any = None) -> Progress:
    return _begin(batched.reset(key, params))


def _begin(state: State) -> Progress:
    """Zero totals for the episodes of the batched ``state`` just reset."""
    size = state.done.shape[0]
    totals = {"score": jnp.zeros(size), **{k: jnp.zeros(size) for k in state.metrics}}
    return Progress(state, totals, jnp.ones(size))


def _advance(batched: Batched, policy: Policy, progress: Progress, steps: int) -> Progress:
    """``steps`` agent steps; steps after an episode has ended are not counted."""

    def one_step(progress: Progress, _) -> tuple[Progress, None]:
        state = batched.step(progress.state, policy(progress.state))
        new = {"score": state.reward, **state.metrics}
        totals = {k: progress.totals[k] + progress.live * new[k] for k in progress.totals}
        return Progress(state, totals, progress.live * (1.0 - state.done)), None

    return jax.lax.scan(one_step, progress, None, steps)[0]


def make_evaluate(env: Env, policy: Policy, num_episodes: int) -> Callable[..., dict[str, jax.Array]]:
    """A pure ``evaluate(key, params=None)`` running ``num_episodes`` episodes at once.

    Returns per-episode arrays [num_episodes]: ``score`` (the return), and the sum over the
    episode of every metric the env reports. Steps after an episode ends are not counted.
    It is ``make_segments`` in one segment.
    """
    whole = make_segments(env, lambda _, state: policy(state), num_episodes, segments=1)

    def evaluate(key: jax.Array, params: Any = None) -> dict[str, jax.Array]:
        return whole.advance(whole.start(key, params), None).totals

    return evaluate


def evaluate_layouts(env: Env, policy: Policy, keys: jax.Array, params: Any = None) -> dict[str, jax.Array]:
    """``make_evaluate``'s per-episode totals [B] for episodes begun by ``env.reset(keys[i])``
    (keys [B, 2]): any choice of layouts, repeated ones too. ``make_evaluate(env, policy,
    N)(key)`` plays the layouts of ``keys = jax.random.split(key, N)``."""
    params = env.default_params() if params is None else params
    state = jax.vmap(env.reset, in_axes=(0, None))(keys, params)
    return _advance(Batched(env, keys.shape[0]), policy, _begin(state), env.episode_length).totals


def segment_length(episode_length: int, segments: int) -> int:
    """The largest divisor of ``episode_length`` that is at most ``episode_length /
    segments`` (at least 1), so that whole segments make up the episode exactly."""
    most = max(1, episode_length // segments)
    return next(n for n in range(most, 0, -1) if episode_length % n == 0)


def make_segments(env: Env, policy: PolicyOf, num_episodes: int, segments: int = 20) -> Segments:
    """``make_evaluate``'s evaluation in about ``segments`` pieces (``Segments``) of the
    policy ``policy(inputs, state)``, its ``inputs`` given to each advance."""
    batched = Batched(env, num_episodes)
    steps = segment_length(env.episode_length, segments)
    return Segments(start=lambda key, params=None: _start(batched, key, params),
                    advance=lambda progress, inputs: _advance(
                        batched, functools.partial(policy, inputs), progress, steps),
                    steps_per_segment=steps, count=env.episode_length // steps)
