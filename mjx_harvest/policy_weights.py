"""The learned weights of an exported policy, beside its artifact, in a form any jax reads.

A ``jax.export`` artifact loads only in the jax that wrote it or a newer one (``export``), so
a policy trained under a newer jax (the GPU machine's) cannot be played by an older one from
its artifact. Exporting a seed therefore also writes its learned fields
(``algorithms.Algorithm.learned_fields``: networks, temperature, observation statistics; no
optimiser, replay buffer or env state) as flax msgpack beside the artifact:

    RUN_DIR/policy.jaxexport          RUN_DIR/policy.weights.msgpack
    RUN_DIR/policy_best.jaxexport     RUN_DIR/policy_best.weights.msgpack

With the run's config.json they rebuild the policy under any jax (``trainer.exported_seed``):
``mjx-harvest export RUN_DIR`` of a run copied without its checkpoints, ``eval --policy
RUN_DIR`` where this jax cannot read the artifact, and ``train --init-from RUN_DIR``.
"""

from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization


def weights_path(artifact: Path) -> Path:
    """Where the weights of the policy exported to ``artifact`` lie."""
    return Path(artifact).with_suffix(".weights.msgpack")


def save_weights(path: Path, learned: dict[str, Any]) -> None:
    """Writes ``learned`` ({field: pytree of arrays}, one seed) to ``path``."""
    path.write_bytes(serialization.to_bytes(jax.device_get(learned)))


def load_weights(path: Path, like: dict[str, Any]) -> dict[str, Any]:
    """The learned fields saved at ``path``, in the structure of ``like`` ({field: pytree of
    arrays or ``jax.ShapeDtypeStruct``s}, one seed).

    Raises FileNotFoundError naming the path, or ValueError where the file is not such weights
    or its shapes are not ``like``'s (another run's networks)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no policy weights at {path} (`mjx-harvest export RUN_DIR` writes them "
                                "from a checkpoint)")
    try:
        learned = serialization.from_bytes(like, path.read_bytes())
    except Exception as error:  # msgpack and flax raise assorted errors on bytes that do not fit
        raise ValueError(f"{path} does not hold this run's learned weights ({type(error).__name__}: {error})") from error
    saved = [np.shape(x) for x in jax.tree.leaves(learned)]
    wanted = [tuple(x.shape) for x in jax.tree.leaves(like)]
    if jax.tree.structure(learned) != jax.tree.structure(like) or saved != wanted:
        raise ValueError(f"the weights in {path} do not fit the run's config.json (shapes {saved} against "
                         f"{wanted}): export them again from the run that trained them")
    return jax.tree.map(jnp.asarray, learned)
