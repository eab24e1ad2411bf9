"""Running mean and variance of observations (Chan et al.'s parallel update), shared by the
learners for observation normalisation."""

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class RunningStats:
    """count [] (samples seen), mean [obs], sum of squared deviations m2 [obs]."""

    count: jax.Array
    mean: jax.Array
    m2: jax.Array

    @property
    def std(self) -> jax.Array:
        """[obs] standard deviation, at least 1e-6."""
        return jnp.sqrt(jnp.maximum(self.m2 / jnp.maximum(self.count, 1.0), 1e-12))


def init_stats(size: int) -> RunningStats:
    """Stats of no samples: mean 0, std 1 once normalised."""
    return RunningStats(count=jnp.zeros(()), mean=jnp.zeros(size), m2=jnp.zeros(size))


def update_stats(stats: RunningStats, batch: jax.Array) -> RunningStats:
    """Adds ``batch`` [..., obs] (all leading axes are samples)."""
    batch = batch.reshape(-1, stats.mean.shape[0])
    n = batch.shape[0]
    batch_mean = batch.mean(axis=0)
    batch_m2 = ((batch - batch_mean) ** 2).sum(axis=0)
    total = stats.count + n
    delta = batch_mean - stats.mean
    mean = stats.mean + delta * n / total
    m2 = stats.m2 + batch_m2 + delta**2 * stats.count * n / total
    return RunningStats(count=total, mean=mean, m2=m2)


def normalize(stats: RunningStats, obs: jax.Array, clip: float = 10.0) -> jax.Array:
    """``(obs - mean) / std`` clipped to [-clip, clip]; identity while no sample was seen."""
    seen = stats.count > 0
    mean = jnp.where(seen, stats.mean, 0.0)
    std = jnp.where(seen, stats.std, 1.0)
    return jnp.clip((obs - mean) / std, -clip, clip)
