"""A shim that lets brax 0.14.2's trainers run on jax >= 0.10 (benchmark-only).

brax 0.14.2 places its initial training state with ``jax.device_put_replicated`` (PPO's
``train``, SAC's ``_init_training_state``, ``brax.training.pmap.bcast_local_devices``), which
jax deprecated in 0.8.1 and removed in 0.10: ``ppo.train`` then stops with an
``AttributeError`` (google/brax#671; DESIGN.md §5). ``install()`` puts the function back,
only where jax lacks it, so brax itself stays unpatched.

Semantics, as jax's own last implementation (jax 0.9.2, ``jax._src.api``, with the default
``jax_pmap_shmap_merge=True``): every leaf gains a leading axis of size ``len(devices)``,
slice i living on ``devices[i]``, as a ``NamedSharding`` over a 1-D mesh of ``devices``.
One difference, on purpose: jax named that mesh axis ``_device_put_replicated``, while the
arrays that brax's ``jax.pmap(..., axis_name='i')`` returns are sharded over an axis named
``i``, so brax's first pmapped training epoch recompiled on its second call (seen here
with jax 0.9.2; google/brax#674 fixes it in brax). The shim names the axis ``i``, brax's
pmap axis name, so that brax's timings include one compilation of its epoch, as ours do.
"""

from typing import Any, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

BRAX_PMAP_AXIS = "i"  # brax.training.agents.{ppo,sac}.train._PMAP_AXIS_NAME


def device_put_replicated(tree: Any, devices: Sequence[jax.Device]) -> Any:
    """``tree`` with every leaf ``x`` as ``[len(devices), *x.shape]`` copies, one per device."""
    if not devices:
        raise ValueError("device_put_replicated needs a non-empty sequence of devices")
    sharding = NamedSharding(Mesh(np.array(devices), (BRAX_PMAP_AXIS,)), PartitionSpec(BRAX_PMAP_AXIS))
    return jax.tree.map(lambda x: jax.device_put(jnp.stack([jnp.asarray(x)] * len(devices)), sharding), tree)


def install() -> bool:
    """Defines ``jax.device_put_replicated`` where this jax has none; True if it did."""
    if hasattr(jax, "device_put_replicated"):
        return False
    jax.device_put_replicated = device_put_replicated
    return True
