"""Orbax checkpoints of a training run's state, saved between chunks.

A checkpoint is the whole train state (networks, optimisers, replay buffer, env states,
PRNG keys, all seeds) plus the number of chunks done, so a resumed run continues exactly
where the saved one stood. Restoring checks that a checkpoint exists and matches the run.
Orbax cannot store arrays of size zero (MJX's data has some, e.g. ``act`` of a model
without actuator states), so those leaves are left out and rebuilt from the structure.
"""

from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import orbax.checkpoint as ocp


class CheckpointError(RuntimeError):
    """A checkpoint to resume from is missing or cannot be read."""


def manager(directory: Path, keep: int = 2) -> ocp.CheckpointManager:
    """A manager keeping the last ``keep`` checkpoints under ``directory`` (absolute)."""
    options = ocp.CheckpointManagerOptions(max_to_keep=keep, create=True)
    return ocp.CheckpointManager(directory, options=options, item_names=("state", "progress"))


def has_checkpoint(directory: Path) -> bool:
    """Whether ``directory`` (absolute) holds a saved checkpoint."""
    mgr = manager(directory)
    try:
        return mgr.latest_step() is not None
    finally:
        mgr.close()


def _stored_leaves(state: Any) -> dict[str, Any]:
    """The leaves of ``state`` that have elements, keyed by their position."""
    return {str(i): leaf for i, leaf in enumerate(jax.tree.leaves(state)) if leaf.size}


def _rebuild(like: Any, stored: dict[str, Any]) -> Any:
    """``like``'s structure with the stored leaves and empty arrays for the size-0 ones."""
    leaves, treedef = jax.tree.flatten(like)
    rebuilt = [stored[str(i)] if leaf.size else jnp.zeros(leaf.shape, leaf.dtype) for i, leaf in enumerate(leaves)]
    return jax.tree.unflatten(treedef, rebuilt)


def save(mgr: ocp.CheckpointManager, chunks_done: int, state: Any, progress: dict) -> None:
    """Saves ``state`` and the JSON ``progress`` as checkpoint ``chunks_done`` (blocking).

    An interrupt (Ctrl-C, or ``timeout -s INT`` cutting a run) that arrives while orbax
    finishes the save in its background thread waits for it to land before it propagates,
    so a cut run keeps the checkpoint it was writing (about a second); a second interrupt
    abandons it."""
    mgr.save(chunks_done, args=ocp.args.Composite(state=ocp.args.StandardSave(_stored_leaves(state)),
                                                  progress=ocp.args.JsonSave(progress)))
    try:
        mgr.wait_until_finished()
    except KeyboardInterrupt:
        mgr.wait_until_finished()
        raise


def restore_latest(mgr: ocp.CheckpointManager, like: Any) -> tuple[int, Any, dict]:
    """``(chunks_done, state, progress)`` of the newest checkpoint; ``like`` gives the
    structure (arrays or ``jax.ShapeDtypeStruct``s). Raises CheckpointError if there is
    none or it does not fit ``like``."""
    step = mgr.latest_step()
    if step is None:
        raise CheckpointError(f"no checkpoint in {mgr.directory}: nothing to resume "
                              "(start the run again without --resume)")
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, _stored_leaves(like))
    try:
        restored = mgr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract),
                                                             progress=ocp.args.JsonRestore()))
    except Exception as error:  # orbax raises many types for unreadable or mismatched files
        raise CheckpointError(f"checkpoint {step} in {mgr.directory} cannot be restored "
                              f"({type(error).__name__}: {error}); it is corrupt or from another "
                              "config: delete it to resume from an older one") from error
    return step, _rebuild(like, restored.state), restored.progress
