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
        init = nn.initializers.variance_scaling(self.final_scale, "fan_avg", "uniform")
        return nn.Dense(self.out, kernel_init=init)(x)
