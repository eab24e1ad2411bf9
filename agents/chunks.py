"""What SAC and PPO share in running train steps: chunks, their metrics, the whole run.

A *chunk* is ``n`` train steps in one ``lax.scan``; the host loop of the CLI runs the same
compiled chunk again and again, checkpointing between chunks, and ``make_train`` scans over
chunks so that the whole run, evaluation included, is one XLA program. Both learners give
per-train-step metrics with ``returns_sum`` (the summed returns of the episodes that ended
in the step) and ``episodes`` (how many ended), and optionally ``updated`` (1 where the
step made gradient updates); ``summarise`` turns [n] of them into one row per chunk.
"""

import dataclasses
from typing import Any, Callable

import jax
import jax.numpy as jnp

from mjx_harvest.env import Env
from mjx_harvest.evaluate import make_evaluate

Metrics = dict[str, jax.Array]
InitFn = Callable[[jax.Array], Any]
ChunkFn = Callable[[Any], tuple[Any, Metrics]]
StepFn = Callable[[Any], tuple[Any, Metrics]]
ProgressFn = Callable[[jax.Array, Metrics], None]

_EPISODE_KEYS = ("returns_sum", "episodes", "updated")


def summarise(per_step: Metrics) -> Metrics:
    """One row from per-train-step metrics [n]: losses averaged over the steps that updated
    (0 if none did), ``episode_return`` the mean return of the episodes that ended (NaN if
    none did) and ``episodes`` their count."""
    updated = per_step.get("updated", jnp.ones_like(per_step["episodes"]))
    losses = {k: v for k, v in per_step.items() if k not in _EPISODE_KEYS}
    out = {k: jnp.sum(v * updated) / jnp.maximum(jnp.sum(updated), 1.0) for k, v in losses.items()}
    episodes = jnp.sum(per_step["episodes"])
    out["episode_return"] = jnp.where(
        episodes > 0, jnp.sum(per_step["returns_sum"]) / jnp.maximum(episodes, 1.0), jnp.nan)
    return {**out, "episodes": episodes}


def scan_chunk(step: StepFn, counters: Callable[[Any], Metrics], length: int) -> ChunkFn:
    """``chunk(state) -> (state, row)``: ``length`` calls of ``step`` in a scan; the row is
    ``summarise``'s plus ``counters(state)`` after the chunk (env steps, updates)."""

    def chunk(state):
        state, per_step = jax.lax.scan(lambda s, _: step(s), state, None, length)
        return state, {**summarise(per_step), **counters(state)}

    return chunk


def evaluate_actor(env: Env, act: Callable[[jax.Array], jax.Array], num_episodes: int, key: jax.Array,
                   env_params: Any = None) -> Metrics:
    """Per-episode totals [num_episodes] (``make_evaluate``'s: ``score`` and every env
    metric) of the policy ``act(obs [b, obs]) -> actions [b, act]`` on bare ``env`` with its
    traced ``env_params`` (None: ``env.default_params()``)."""
    return make_evaluate(env, lambda state: act(state.obs), num_episodes)(key, env_params)


@dataclasses.dataclass(frozen=True)
class Chunked:
    """A learner's run cut into chunks, all functions pure.

    ``init(key, env_params=None)`` the train state; ``chunk(state)`` ``chunk_train_steps``
    train steps; ``make_chunk(n)`` a chunk of ``n`` steps (for a remainder);
    ``evaluate(state, key, env_params=None)`` the deterministic policy's per-episode totals
    [eval_episodes] (``evaluate_actor``). ``env_params`` are the env's traced parameters
    (None: its ``default_params()``, which a trace holds as constants); the chunk takes them
    from the env states in ``state``. Passed as arguments, they let runs that differ only in
    them (a reward weight, a gain) share every compiled program.
    """

    init: InitFn
    chunk: ChunkFn
    make_chunk: Callable[[int], ChunkFn]
    evaluate: Callable[[Any, jax.Array], jax.Array]
    num_train_steps: int
    chunk_train_steps: int

    @property
    def num_chunks(self) -> int:
        """Chunks in the run, the last one possibly shorter."""
        return -(-self.num_train_steps // self.chunk_train_steps)

    def chunk_lengths(self) -> list[int]:
        """Train steps in each chunk of the run."""
        full, rest = divmod(self.num_train_steps, self.chunk_train_steps)
        return [self.chunk_train_steps] * full + ([rest] if rest else [])


def make_train(chunked: Chunked, on_progress: ProgressFn | None = None
               ) -> Callable[[jax.Array], tuple[Any, Metrics]]:
    """A pure ``train(key) -> (state, metrics)``: every chunk, then the evaluation.

    Metrics: each chunk's row stacked [num_chunks], and ``eval_return`` [] with
    ``eval_returns`` [eval_episodes]. ``on_progress(env_steps, row)``, if given, is called
    after every chunk from inside the program (``jax.debug.callback``).
    """
    full, rest = divmod(chunked.num_train_steps, chunked.chunk_train_steps)
    rest_chunk = chunked.make_chunk(rest) if rest else None

    def run_chunk(state, fn: ChunkFn):
        state, row = fn(state)
        if on_progress is not None:
            jax.debug.callback(on_progress, row["env_steps"], row)
        return state, row

    def train(key: jax.Array) -> tuple[Any, Metrics]:
        init_key, eval_key = jax.random.split(key)
        state, rows = jax.lax.scan(lambda s, _: run_chunk(s, chunked.chunk), chunked.init(init_key),
                                   None, full)
        if rest_chunk is not None:
            state, last = run_chunk(state, rest_chunk)
            rows = jax.tree.map(lambda m, x: jnp.concatenate([m, x[None]]), rows, last)
        scores = chunked.evaluate(state, eval_key)["score"]
        return state, {**rows, "eval_return": jnp.mean(scores), "eval_returns": scores}

    return train
