"""Warm starts: a new run whose learned networks come from another run's latest checkpoint.

``mjx-harvest train TASK --init-from RUN_DIR`` fine-tunes a trained policy, on the same task
config or a changed one: a curriculum, e.g. a ball_balance policy trained with the brick out
of reach (``--override brick_azimuth_rad=2.5``), then trained with it. Only the learner's
``learned_fields`` (``algorithms.Algorithm``: networks, temperature, observation statistics)
are copied, from the source run's best seed to every seed of the new run; optimisers, replay
buffer, env states and counters start fresh, so the new run's env steps count from 0.
"""

from typing import Any

import jax
import jax.numpy as jnp

from mjx_harvest import checkpoints
from mjx_harvest.run_dir import RunDir, RunSpec


def source_of(spec: RunSpec) -> tuple[RunDir, RunSpec]:
    """The run ``spec.init_from`` and its spec, checked before anything compiles: raises
    FileNotFoundError where it is no run directory, ValueError where it trains another
    learner or task, CheckpointError where it has no checkpoint."""
    source = RunDir(spec.init_from)
    source_spec = source.read_spec()
    for what, ours, theirs in (("algorithm", spec.algo, source_spec.algo), ("task", spec.task, source_spec.task)):
        if ours != theirs:
            raise ValueError(f"--init-from {source.root} is a run of {what} {theirs!r}; this run's {what} is "
                             f"{ours!r}: warm-start from a run of the same {what}")
    mgr = checkpoints.manager(source.checkpoints)
    try:
        if mgr.latest_step() is None:
            raise checkpoints.CheckpointError(f"--init-from {source.root} has no checkpoint to start from: "
                                              "train that run first (or name another run directory)")
    finally:
        mgr.close()
    return source, source_spec


def seed_fields(state: Any, seed: int, fields: tuple[str, ...]) -> dict[str, Any]:
    """{field: pytree} of seed ``seed``'s ``fields`` in the train state [seeds, ...]."""
    return {name: jax.tree.map(lambda x: x[seed], getattr(state, name)) for name in fields}


def apply(state: Any, learned: dict[str, Any]) -> Any:
    """``state`` [seeds, ...] with each learned field replaced by ``learned``'s (one seed,
    copied to every seed). Raises ValueError naming the first field whose structure or
    shapes differ (other hidden sizes, another observation or action size)."""
    replaced = {}
    for name, source in learned.items():
        ours = getattr(state, name)
        our_shapes = [x.shape[1:] for x in jax.tree.leaves(ours)]
        source_shapes = [jnp.shape(x) for x in jax.tree.leaves(source)]
        if jax.tree.structure(ours) != jax.tree.structure(source) or our_shapes != source_shapes:
            raise ValueError(f"--init-from: the source run's {name} do not fit this run's (shapes "
                             f"{source_shapes} against {our_shapes}): keep the networks' sizes and the task's "
                             "observation and action the same")
        replaced[name] = jax.tree.map(lambda x, s: jnp.broadcast_to(jnp.asarray(s, x.dtype), x.shape), ours, source)
    return state.replace(**replaced)
