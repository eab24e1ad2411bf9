"""Exported policies: a deterministic policy as a serialised ``jax.export`` artifact.

The artifact maps observations [b, obs] (any batch b) to actions [b, act] in [-1, 1], with
the network weights and the observation normalisation baked in as constants, compiled for
the CPU and CUDA. ``load_policy`` needs only jax: no training code, no flax.

>>> act = load_policy("runs/harvest_sac/policy.jaxexport")
>>> actions = act(obs)  # obs [b, obs] float32
"""

import json
from pathlib import Path
from typing import Callable

import jax
import jax.numpy as jnp
from jax import export

PLATFORMS = ("cpu", "cuda")


class ArtifactTooNew(ValueError):
    """The artifact's program was written by a jax newer than this one can read."""


def export_policy(act: Callable[[jax.Array], jax.Array], obs_size: int, path: Path, info: dict) -> None:
    """Writes ``act`` (obs [b, obs_size] -> actions [b, act]) to ``path`` and ``info`` (what
    the policy is for: task, config, sizes) beside it as ``path`` with suffix ``.json``."""
    batch = export.symbolic_shape("b")[0]
    exported = export.export(jax.jit(act), platforms=PLATFORMS)(
        jax.ShapeDtypeStruct((batch, obs_size), jnp.float32))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(exported.serialize())
    info = {**info, "obs_size": obs_size, "action_size": int(exported.out_avals[0].shape[-1]),
            "jax_version": jax.__version__}
    path.with_suffix(".json").write_text(json.dumps(info, indent=2) + "\n")


def policy_info(path: Path) -> dict:
    """The ``info`` written beside the artifact at ``path``."""
    return json.loads(Path(path).with_suffix(".json").read_text())


def load_policy(path: str | Path) -> Callable[[jax.Array], jax.Array]:
    """The policy exported at ``path`` as a function obs [b, obs] -> actions [b, act].

    Raises FileNotFoundError naming the path, or ValueError if the file is not an artifact
    or (ArtifactTooNew) was written by a jax too new for this one to read (its StableHLO is
    parsed here, not at the first call).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no exported policy at {path} (write one with `mjx-harvest export RUN_DIR`)")
    try:
        exported = export.deserialize(bytearray(path.read_bytes()))
    except Exception as error:  # flatbuffers raises assorted errors on bytes it cannot parse
        raise ValueError(f"{path} is not a jax.export policy artifact ({type(error).__name__}: {error})") from error
    try:
        exported.mlir_module()
    except jax.errors.JaxRuntimeError as error:
        raise ArtifactTooNew(_unreadable(path, error)) from error
    return exported.call


def _unreadable(path: Path, error: Exception) -> str:
    """Why this jax cannot read the StableHLO of the artifact at ``path``, and the fixes."""
    info = path.with_suffix(".json")
    written = json.loads(info.read_text()).get("jax_version") if info.is_file() else None
    return (f"this jax ({jax.__version__}) cannot read the program in {path}, written by jax "
            f"{written or '(version not recorded)'}: a jax.export artifact loads in the jax that wrote it "
            "or a newer one (StableHLO promises older readers only a few weeks). Re-export it with "
            "this jax from its run's checkpoint or the weights beside it (`mjx-harvest export RUN_DIR`), "
            f"or run it under a jax at least as new as the writer's. ({error})")
