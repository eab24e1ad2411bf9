"""SAC networks: a tanh-squashed Gaussian actor and twin Q critics, as pure functions.

``SACNetworks`` bundles four pure functions (brax's ``FeedForwardNetwork`` idea), so that the
losses see only functions of params and arrays and tests can swap in stubs:

- ``init(key) -> (actor_params, critic_params)``
- ``sample(actor_params, obs [..., obs], key) -> (action [..., act] in (-1, 1), log_prob [...])``
- ``sample_with(actor_params, obs [..., obs], eps [..., act]) -> (action, log_prob)``: the same
  sample from given standard normal noise ``eps`` (``sample`` draws it from ``key``)
- ``mode(actor_params, obs [..., obs]) -> action [..., act]`` (the deterministic action)
- ``q(critic_params, obs [..., obs], action [..., act]) -> [..., 2]`` (the two critics)

Observations reaching these functions are already normalised; ``make_inference_fn`` folds the
running observation statistics in for acting.
"""

import dataclasses
import math
from typing import Any, Callable, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

from mjx_harvest.agents.mlp import MLP
from mjx_harvest.agents.running_stats import RunningStats, normalize
from mjx_harvest.agents.set_encoder import encode_sets
from mjx_harvest.env import ObservationSets

# Bounds of the actor's log standard deviation (a smooth squash keeps gradients everywhere).
LOG_STD_MIN = -5.0
LOG_STD_MAX = 2.0
INIT_LOG_STD = 0.5 * (LOG_STD_MIN + LOG_STD_MAX)  # -1.5: a standard deviation of 0.22

Params = Any


class TanhGaussianActor(nn.Module):
    """obs [..., obs] -> (mean [..., act], log_std [..., act]) of the Gaussian before tanh.
    With ``sets``, the observation's sets are encoded first (``set_encoder.SetTorso``)."""

    hidden: Sequence[int]
    action_size: int
    activation: str = "relu"
    init_log_std: float = INIT_LOG_STD  # the log std of the untrained actor, in (LOG_STD_MIN, LOG_STD_MAX)
    sets: ObservationSets = ()
    set_width: int = 0

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = encode_sets(obs, self.sets, self.set_width)
        out = MLP(self.hidden, 2 * self.action_size, self.activation, final_scale=0.01)(x)
        mean, raw_log_std = jnp.split(out, 2, axis=-1)
        half_range = 0.5 * (LOG_STD_MAX - LOG_STD_MIN)
        offset = math.atanh((self.init_log_std - LOG_STD_MIN) / half_range - 1.0)  # raw output ~0 at init
        log_std = LOG_STD_MIN + half_range * (jnp.tanh(raw_log_std + offset) + 1.0)
        return mean, log_std


class TwinQ(nn.Module):
    """(obs [..., obs], action [..., act]) -> [..., 2]: two independent Q networks, each
    with its own set encoder of the observation where ``sets`` is given."""

    hidden: Sequence[int]
    activation: str = "relu"
    sets: ObservationSets = ()
    set_width: int = 0

    @nn.compact
    def __call__(self, obs: jax.Array, action: jax.Array) -> jax.Array:
        qs = []
        for _ in range(2):
            x = jnp.concatenate([encode_sets(obs, self.sets, self.set_width), action], axis=-1)
            qs.append(MLP(self.hidden, 1, self.activation)(x))
        return jnp.concatenate(qs, axis=-1)


@dataclasses.dataclass(frozen=True)
class SACNetworks:
    """The actor's and critics' pure functions (see the module docstring for signatures)."""

    init: Callable[[jax.Array], tuple[Params, Params]]
    sample: Callable[[Params, jax.Array, jax.Array], tuple[jax.Array, jax.Array]]
    mode: Callable[[Params, jax.Array], jax.Array]
    q: Callable[[Params, jax.Array, jax.Array], jax.Array]
    obs_size: int
    action_size: int
    sample_with: Callable[[Params, jax.Array, jax.Array], tuple[jax.Array, jax.Array]]


def tanh_gaussian_log_prob(u: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """log density of ``tanh(u)`` for ``u ~ N(mean, exp(log_std)^2)``: [..., act] -> [...].

    ``sum log N(u) - sum log(1 - tanh(u)^2)``, with the correction in the stable form
    ``log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2 u))``.
    """
    z = (u - mean) * jnp.exp(-log_std)
    gaussian = jnp.sum(-0.5 * z**2 - log_std - 0.5 * jnp.log(2.0 * jnp.pi), axis=-1)
    log_det = jnp.sum(2.0 * (jnp.log(2.0) - u - jax.nn.softplus(-2.0 * u)), axis=-1)
    return gaussian - log_det


def squash_gaussian(mean: jax.Array, log_std: jax.Array, eps: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The reparameterised sample ``tanh(mean + std * eps)`` [..., act] of standard normal
    noise ``eps`` [..., act], and its log-prob [...]."""
    u = mean + jnp.exp(log_std) * eps
    return jnp.tanh(u), tanh_gaussian_log_prob(u, mean, log_std)


def sample_tanh_gaussian(
    mean: jax.Array, log_std: jax.Array, key: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """A reparameterised sample ``tanh(mean + std * eps)`` [..., act], eps ~ N(0, 1) drawn
    from ``key``, and its log-prob [...]."""
    return squash_gaussian(mean, log_std, jax.random.normal(key, mean.shape, mean.dtype))


def make_sac_networks(
    obs_size: int, action_size: int, hidden: Sequence[int] = (256, 256), activation: str = "relu",
    init_log_std: float = INIT_LOG_STD, sets: ObservationSets = (), set_width: int = 0,
) -> SACNetworks:
    """The actor and twin critics, each an MLP of ``hidden`` sizes; the untrained actor's
    Gaussian has a log standard deviation of about ``init_log_std``. With ``sets``
    (``Env.observation_sets``) each first encodes them with items of ``set_width`` features."""
    actor = TanhGaussianActor(tuple(hidden), action_size, activation, init_log_std, sets, set_width)
    critic = TwinQ(tuple(hidden), activation, sets, set_width)

    def init(key: jax.Array) -> tuple[Params, Params]:
        actor_key, critic_key = jax.random.split(key)
        obs, action = jnp.zeros((1, obs_size)), jnp.zeros((1, action_size))
        return actor.init(actor_key, obs), critic.init(critic_key, obs, action)

    def sample(params: Params, obs: jax.Array, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        return sample_tanh_gaussian(*actor.apply(params, obs), key)

    def sample_with(params: Params, obs: jax.Array, eps: jax.Array) -> tuple[jax.Array, jax.Array]:
        return squash_gaussian(*actor.apply(params, obs), eps)

    def mode(params: Params, obs: jax.Array) -> jax.Array:
        return jnp.tanh(actor.apply(params, obs)[0])

    return SACNetworks(init=init, sample=sample, mode=mode, q=critic.apply,
                       obs_size=obs_size, action_size=action_size, sample_with=sample_with)


def make_inference_fn(
    networks: SACNetworks,
) -> Callable[[tuple[RunningStats | None, Params], jax.Array, jax.Array, bool], jax.Array]:
    """``policy(params, obs [..., obs], key, deterministic) -> action [..., act]``.

    ``params`` is ``(obs_stats, actor_params)``: raw observations are normalised with the
    running statistics the actor was trained with (``obs_stats=None``: not normalised).
    ``deterministic`` (a bool, or a traced bool) picks ``tanh(mean)`` instead of a sample.
    """

    def policy(params: tuple[RunningStats | None, Params], obs: jax.Array, key: jax.Array,
               deterministic: bool = False) -> jax.Array:
        obs_stats, actor_params = params
        obs = obs if obs_stats is None else normalize(obs_stats, obs)
        if isinstance(deterministic, bool):
            if deterministic:
                return networks.mode(actor_params, obs)
            return networks.sample(actor_params, obs, key)[0]
        return jnp.where(deterministic, networks.mode(actor_params, obs),
                         networks.sample(actor_params, obs, key)[0])

    return policy
