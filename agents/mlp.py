"""The multilayer perceptron that the learners' networks are built from."""

from typing import Sequence

import flax.linen as nn
import jax


class MLP(nn.Module):
    """Dense layers of ``hidden`` sizes with ``activation``, then a linear layer of ``out``.

    Input [..., in]; output [..., out].
    """

    hidden: Sequence[int]
    out: int
    activation: str = "silu"
    final_scale: float = 1.0

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        act = getattr(nn, self.activation)
        for width in self.hidden:
            x = act(nn.Dense(width, kernel_init=nn.initializers.lecun_uniform())(x))
        return nn.Dense(self.out, kernel_init=final_layer_init(self.final_scale))(x)


def final_layer_init(scale: float) -> jax.nn.initializers.Initializer:
    """The kernel initialiser of an ``MLP``'s last layer: variance ``scale`` / fan_avg, uniform."""
    return nn.initializers.variance_scaling(scale, "fan_avg", "uniform")
