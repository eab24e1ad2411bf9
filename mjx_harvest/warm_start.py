"""Warm starts: a new run whose learned networks come from another run's latest checkpoint
(or, for a run copied without its checkpoints, from its exported weights: ``policy_weights``).

``mjx-harvest train TASK --init-from RUN_DIR`` fine-tunes a trained policy, on the same task
config or a changed one: a curriculum, e.g. a ball_balance policy trained with the brick out
of reach (``--override brick_azimuth_rad=2.5``), then trained with it. Only the learner's
``learned_fields`` (``algorithms.Algorithm``: networks, temperature, observation statistics)
are copied, from the source run's best seed to every seed of the new run; optimisers, replay
buffer, env states and counters start fresh, so the new run's env steps count from 0.

The new run may observe more than the source where its config appends inputs after the
source's (harvest's ``observe_obstacles`` or ``observe_fruit`` on a blind policy): the
source's networks are then widened with zero weights on the new inputs (``widen_inputs``), so
the warm run starts out acting as the source did and learns what the new inputs are worth.
"""

import functools
from typing import Any

import jax
import jax.numpy as jnp

from mjx_harvest import checkpoints
from mjx_harvest.policy_weights import weights_path
from mjx_harvest.run_dir import RunDir, RunSpec


def source_of(spec: RunSpec) -> tuple[RunDir, RunSpec]:
    """The run ``spec.init_from`` and its spec, checked before anything compiles: raises
    FileNotFoundError where it is no run directory, ValueError where it trains another
    learner or task, CheckpointError where it has neither a checkpoint nor exported weights
    (``policy_weights``)."""
    source = RunDir(spec.init_from)
    source_spec = source.read_spec()
    for what, ours, theirs in (("algorithm", spec.algo, source_spec.algo), ("task", spec.task, source_spec.task)):
        if ours != theirs:
            raise ValueError(f"--init-from {source.root} is a run of {what} {theirs!r}; this run's {what} is "
                             f"{ours!r}: warm-start from a run of the same {what}")
    if not (checkpoints.has_checkpoint(source.checkpoints) or weights_path(source.policy).is_file()):
        raise checkpoints.CheckpointError(f"--init-from {source.root} has no checkpoint and no exported weights "
                                          "to start from: train that run first (or name another run directory)")
    return source, source_spec


def widen_inputs(learned: dict[str, Any], state: Any) -> dict[str, Any]:
    """``learned`` (one seed, observations [source]) fitted to the fresh ``state`` [seeds, ...]
    that observes ``extra`` more numbers, appended after the source's [source + extra].

    Each network's first-layer kernel [source (+ act), hidden] gets ``extra`` zero rows after
    its ``source`` observation rows, so that the widened network computes what the source's
    did whatever the new inputs are. The observation statistics get the new inputs' mean and
    variance over ``state``'s reset observations, weighted by the source's sample count so
    that they update at the same rate as the rest. Unchanged where ``state`` observes no more.
    """
    stats = learned["obs_stats"]
    source = stats.mean.shape[-1]
    extra = state.obs_stats.mean.shape[-1] - source
    if extra <= 0:
        return learned
    new_inputs = state.env_state.obs[..., source:].reshape(-1, extra)
    widened = {name: jax.tree_util.tree_map_with_path(functools.partial(_widen_first_kernel, at=source, extra=extra),
                                                      tree)
               for name, tree in learned.items() if name != "obs_stats"}
    widened["obs_stats"] = stats.replace(mean=jnp.concatenate([stats.mean, new_inputs.mean(axis=0)]),
                                         m2=jnp.concatenate([stats.m2, new_inputs.var(axis=0) * stats.count]))
    return widened


def _widen_first_kernel(path: tuple, leaf: jax.Array, at: int, extra: int) -> jax.Array:
    """``leaf`` with ``extra`` zero rows inserted at row ``at`` where ``path`` names the kernel
    of an MLP's first Dense layer (the layer that sees the observation); else ``leaf``."""
    names = [getattr(entry, "key", None) for entry in path]
    if names[-2:] != ["Dense_0", "kernel"]:
        return leaf
    leaf = jnp.asarray(leaf)
    return jnp.concatenate([leaf[:at], jnp.zeros((extra,) + leaf.shape[1:], leaf.dtype), leaf[at:]])


def apply(state: Any, learned: dict[str, Any]) -> Any:
    """``state`` [seeds, ...] with each learned field replaced by ``learned``'s (one seed,
    copied to every seed), widened first where ``state`` observes more (``widen_inputs``).
    Raises ValueError naming the first field whose structure or shapes differ (other hidden
    sizes, another action size, fewer observations or new ones not appended)."""
    learned = widen_inputs(learned, state)
    replaced = {}
    for name, source in learned.items():
        ours = getattr(state, name)
        our_shapes = [x.shape[1:] for x in jax.tree.leaves(ours)]
        source_shapes = [jnp.shape(x) for x in jax.tree.leaves(source)]
        if jax.tree.structure(ours) != jax.tree.structure(source) or our_shapes != source_shapes:
            raise ValueError(f"--init-from: the source run's {name} do not fit this run's (shapes "
                             f"{source_shapes} against {our_shapes}): keep the networks' sizes and the task's "
                             "action the same, and its observation the same or with inputs appended")
        replaced[name] = jax.tree.map(lambda x, s: jnp.broadcast_to(jnp.asarray(s, x.dtype), x.shape), ours, source)
    return state.replace(**replaced)
