"""Warm starts: a new run whose learned networks come from another run's latest checkpoint
(or, for a run copied without its checkpoints, from its exported weights: ``policy_weights``).

``mjx-harvest train TASK --init-from RUN_DIR`` fine-tunes a trained policy, on the same task
config or a changed one: a curriculum, e.g. a ball_balance policy trained with the brick out
of reach (``--override brick_azimuth_rad=2.5``), then trained with it. Only the learner's
``learned_fields`` (``algorithms.Algorithm``: networks, temperature, observation statistics)
are copied, from the source run's best seed to every seed of the new run; optimisers, replay
buffer, env states and counters start fresh, so the new run's env steps count from 0.

The new run may observe more than the source where its config adds parts to the source's
observation (harvest's ``observe_stem`` or ``observe_obstacles`` on a blind policy, or
``observe_time`` on one that sees the canopy): the parts are matched by name
(``Env.observation_blocks``, wherever each sits), and the source's networks are widened with
zero weights on the new inputs (``widen_inputs``), so the warm run starts out acting as the
source did and learns what the new inputs are worth.
"""

import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_harvest import checkpoints
from mjx_harvest.env import ObservationBlocks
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


def input_rows(source: ObservationBlocks, ours: ObservationBlocks) -> np.ndarray:
    """[source observation] the index in ``ours``'s observation of each of ``source``'s inputs,
    their parts (``Env.observation_blocks``) matched by name wherever each sits. Raises
    ValueError naming a part of the source's observation that ``ours`` lacks or sizes otherwise."""
    offsets = dict(zip((name for name, _ in ours), np.cumsum([0] + [size for _, size in ours])))
    sizes = dict(ours)
    rows = []
    for name, size in source:
        if sizes.get(name) != size:
            ours_of_it = f"observes {sizes[name]} numbers of it" if name in sizes else "observes none of it"
            raise ValueError(f"--init-from: the source run observes {name!r} ({size} numbers) and this run "
                             f"{ours_of_it} (its parts: {list(ours)}): observe what the source did and add "
                             "parts to it")
        rows.append(offsets[name] + np.arange(size))
    return np.concatenate(rows)


SETS_NOT_WIDENED = ("--init-from: this run's observation has other parts than the source's, and its networks "
                    "encode sets of items (set_width > 0), whose first layers a warm start cannot widen: "
                    "warm-start from a run that observes the same parts, or set set_width=0")


def refuse_widening_sets(rows: np.ndarray, ours: int, encodes_sets: bool) -> None:
    """Raises ValueError (``SETS_NOT_WIDENED``) where a source whose networks encode sets of
    items (``encodes_sets``) would need widening: its inputs at ``rows`` (``input_rows``) are
    not the whole of our observation of ``ours`` numbers, as they are."""
    if encodes_sets and not np.array_equal(rows, np.arange(ours)):
        raise ValueError(SETS_NOT_WIDENED)


def widen_inputs(learned: dict[str, Any], rows: np.ndarray, new_obs: jax.Array) -> dict[str, Any]:
    """``learned`` (one seed, observations [source]) fitted to a run whose observation
    [ours] holds the source's inputs at ``rows`` [source] (``input_rows``) and new ones
    elsewhere, of which ``new_obs`` [n, ours] are reset observations.

    Each network's first-layer kernel [source (+ act), hidden] gets its source rows moved to
    ``rows`` and zero rows for the new inputs (the action rows, a critic's, after them), so
    that the widened network computes what the source's did whatever the new inputs are. The
    observation statistics get the new inputs' mean and variance over ``new_obs``, weighted
    by the source's sample count so that they update at the same rate as the rest.
    Unchanged where the observation is the source's. Raises ValueError where it is not and a
    network encodes sets of items (``set_encoder``), whose first layers this cannot widen.
    """
    stats = learned["obs_stats"]
    ours = new_obs.shape[-1]
    if np.array_equal(rows, np.arange(ours)):
        return learned
    paths = [path for tree in learned.values() for path, _ in jax.tree_util.tree_leaves_with_path(tree)]
    if any(name.startswith("SetTorso") for path in paths for name in _names(path)):
        raise ValueError(SETS_NOT_WIDENED)
    widen = functools.partial(_widen_first_kernel, rows=rows, ours=ours)
    widened = {name: jax.tree_util.tree_map_with_path(widen, tree) for name, tree in learned.items()
               if name != "obs_stats"}
    widened["obs_stats"] = stats.replace(mean=new_obs.mean(axis=0).at[rows].set(stats.mean),
                                         m2=(new_obs.var(axis=0) * stats.count).at[rows].set(stats.m2))
    return widened


def _widen_first_kernel(path: tuple, leaf: jax.Array, rows: np.ndarray, ours: int) -> jax.Array:
    """``leaf`` [source (+ act), ...] as [ours (+ act), ...], its source rows at ``rows`` and
    zeros elsewhere, where ``path`` names the kernel of an MLP's first Dense layer (the layer
    that sees the observation); else ``leaf``."""
    if _names(path)[-2:] != ["Dense_0", "kernel"]:
        return leaf
    leaf = jnp.asarray(leaf)
    source = len(rows)
    widened = jnp.zeros((ours + leaf.shape[0] - source,) + leaf.shape[1:], leaf.dtype)
    return widened.at[rows].set(leaf[:source]).at[ours:].set(leaf[source:])


def _names(path: tuple) -> list[str]:
    """The dict keys along a pytree ``path`` ("" for entries of other kinds)."""
    return [str(getattr(entry, "key", "")) for entry in path]


def apply(state: Any, learned: dict[str, Any], source_blocks: ObservationBlocks,
          blocks: ObservationBlocks) -> Any:
    """``state`` [seeds, ...] with each learned field replaced by ``learned``'s (one seed,
    copied to every seed), widened first where ``state``'s observation (of parts ``blocks``)
    adds parts to the source's (``source_blocks``; ``widen_inputs``). Raises ValueError
    naming a part of the source's observation this run lacks, or the first field whose
    structure or shapes differ (other hidden sizes, another action size)."""
    rows = input_rows(source_blocks, blocks)
    learned = widen_inputs(learned, rows, state.env_state.obs.reshape(-1, state.env_state.obs.shape[-1]))
    replaced = {}
    for name, source in learned.items():
        ours = getattr(state, name)
        our_shapes = [x.shape[1:] for x in jax.tree.leaves(ours)]
        source_shapes = [jnp.shape(x) for x in jax.tree.leaves(source)]
        if jax.tree.structure(ours) != jax.tree.structure(source) or our_shapes != source_shapes:
            raise ValueError(f"--init-from: the source run's {name} do not fit this run's (shapes "
                             f"{source_shapes} against {our_shapes}): keep the networks' sizes and the task's "
                             "action the same")
        replaced[name] = jax.tree.map(lambda x, s: jnp.broadcast_to(jnp.asarray(s, x.dtype), x.shape), ours, source)
    return state.replace(**replaced)
