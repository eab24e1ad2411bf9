"""A fixed-size replay buffer that lives on the device as a pytree (a ring buffer).

Every leaf of ``data`` is ``[capacity, ...]``; ``add`` writes a batch at ``insert_index``
(wrapping around, so the newest ``capacity`` items are kept) and ``sample`` draws uniformly
from the ``size`` filled slots. Capacity is static (it sets the shapes) and is always given
explicitly: a buffer sized to the whole run is the trap of DESIGN.md §5.
"""

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class ReplayBuffer:
    """data: pytree of [capacity, ...]; insert_index []: next slot to write; size []: filled."""

    data: Any
    insert_index: jax.Array
    size: jax.Array
    capacity: int = struct.field(pytree_node=False)


def init_buffer(capacity: int, transition_example: Any) -> ReplayBuffer:
    """An empty buffer of ``capacity`` slots shaped like one ``transition_example`` (no batch)."""
    if capacity < 1:
        raise ValueError(f"replay capacity must be >= 1, got {capacity}")
    data = jax.tree.map(
        lambda x: jnp.zeros((capacity, *jnp.shape(x)), jnp.asarray(x).dtype), transition_example
    )
    zero = jnp.zeros((), jnp.int32)
    return ReplayBuffer(data=data, insert_index=zero, size=zero, capacity=capacity)


def add(buffer: ReplayBuffer, transitions: Any) -> ReplayBuffer:
    """Writes ``transitions`` (leaves [B, ...], B <= capacity) after the newest item."""
    batch = jax.tree.leaves(transitions)[0].shape[0]
    if batch > buffer.capacity:
        raise ValueError(f"cannot add {batch} transitions to a buffer of capacity {buffer.capacity}")
    slots = (buffer.insert_index + jnp.arange(batch)) % buffer.capacity
    data = jax.tree.map(lambda store, new: store.at[slots].set(new), buffer.data, transitions)
    return buffer.replace(
        data=data,
        insert_index=(buffer.insert_index + batch) % buffer.capacity,
        size=jnp.minimum(buffer.size + batch, buffer.capacity),
    )


def sample_slots(buffer: ReplayBuffer, key: jax.Array, batch_size: int) -> jax.Array:
    """[batch_size] int32 slots drawn uniformly, with replacement, from the filled ones (slot
    0 while the buffer is empty)."""
    return jax.random.randint(key, (batch_size,), 0, jnp.maximum(buffer.size, 1))


def sample(buffer: ReplayBuffer, key: jax.Array, batch_size: int) -> Any:
    """``batch_size`` items [batch_size, ...] at ``sample_slots`` (all zeros while the buffer
    is empty)."""
    slots = sample_slots(buffer, key, batch_size)
    return jax.tree.map(lambda store: store[slots], buffer.data)
