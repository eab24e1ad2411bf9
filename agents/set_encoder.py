"""A deep-sets torso: the items of an observation encoded one by one and pooled.

An env whose observation holds a set of like items (harvest's branches and leaves with
``observe_obstacles``) names them in ``Env.observation_sets``: ``(offset, count, size)``
per set, ``count`` items of ``size`` numbers each, stored one after another from
``offset``. ``SetTorso`` passes the rest of the observation through unchanged and replaces
each set by one shared MLP applied to every item, pooled by the maximum and the mean over
the items, so that what the network learns about one leaf holds for every leaf, and the
order the items are listed in does not matter (Zaheer et al. 2017, "Deep Sets").
"""

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from mjx_harvest.agents.mlp import MLP
from mjx_harvest.env import ObservationSets


def set_columns(obs_size: int, sets: ObservationSets) -> tuple[np.ndarray, list[np.ndarray]]:
    """(the columns of the observation outside every set [rest], each set's columns [count, size]).

    Raises ValueError where a set reaches past ``obs_size`` or two sets overlap.
    """
    taken = np.zeros(obs_size, bool)
    items = []
    for offset, count, size in sets:
        columns = offset + np.arange(count * size).reshape(count, size)
        if offset < 0 or columns.size == 0 or columns.max() >= obs_size or taken[columns].any():
            raise ValueError(f"observation set (offset={offset}, count={count}, size={size}) does not fit an "
                             f"observation of {obs_size} numbers beside the other sets {sets}")
        taken[columns] = True
        items.append(columns)
    return np.flatnonzero(~taken), items


class SetTorso(nn.Module):
    """obs [..., obs] -> [..., rest + 2 * width * len(sets)]: the columns outside the sets,
    then per set the max and the mean over its items of ``MLP((width,), width)`` of each
    item [..., count, size]. ``sets`` empty: the observation unchanged."""

    sets: ObservationSets
    width: int

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:
        rest, items = set_columns(obs.shape[-1], self.sets)
        parts = [obs[..., rest]]
        for columns in items:
            encoded = MLP((self.width,), self.width)(obs[..., columns])
            parts += [jnp.max(encoded, axis=-2), jnp.mean(encoded, axis=-2)]
        return jnp.concatenate(parts, axis=-1)


def sets_to_encode(set_width: int, env_sets: ObservationSets) -> ObservationSets:
    """The sets a learner with ``set_width`` encodes: ``env_sets`` (``Env.observation_sets``)
    where ``set_width`` > 0, none where it is 0. Raises ValueError where ``set_width`` asks
    for a set encoder and the env's observation has no sets."""
    if set_width and not env_sets:
        raise ValueError(f"set_width={set_width} encodes the sets of items in the observation, and this env's "
                         "observation has none: set set_width=0, or observe them (harvest: "
                         "--override observe_obstacles=true)")
    return env_sets if set_width else ()


def encode_sets(obs: jax.Array, sets: ObservationSets, width: int) -> jax.Array:
    """``SetTorso(sets, width)(obs)`` inside a compact module, ``obs`` itself where ``sets``
    is empty (so that a network without sets keeps its plain parameter tree)."""
    return SetTorso(sets, width)(obs) if sets else obs
