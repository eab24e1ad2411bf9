"""PPO's networks: a Gaussian policy and a value function, and the inference factory.

The policy is a diagonal Gaussian whose mean is an MLP of the (normalised) observation and
whose log standard deviation is a learned vector independent of the state (as in cleanrl's
continuous PPO). Actions are *clipped*, not tanh-squashed: the learner samples
``u ~ N(mean, std)`` and keeps ``u`` (unclipped) in its transitions, so that log-probabilities
and entropy are the plain Gaussian's, exact and cheap; what the env receives is
``clip(u, -1, 1)``. The deterministic action is ``clip(mean, -1, 1)``.
"""

import dataclasses
import math
from typing import Any, Callable, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

from mjx_harvest.agents.mlp import MLP
from mjx_harvest.agents.running_stats import RunningStats, normalize
from mjx_harvest.agents.set_encoder import encode_sets
from mjx_harvest.env import ObservationSets

LOG_2PI = math.log(2.0 * math.pi)
MEAN_INIT_SCALE = 0.01  # the mean's last layer starts this small: the first actions are near 0


class GaussianPolicy(nn.Module):
    """obs [..., obs] -> (mean [..., act], log_std [act]); log_std is state-independent,
    a learnt parameter capped at ``max_log_std`` (None: no cap; where the parameter lies
    above the cap, log_std is the cap and gets no gradient). With ``sets``, the
    observation's sets are encoded first (``set_encoder.SetTorso``)."""

    hidden: Sequence[int]
    action_size: int
    init_log_std: float = 0.0
    sets: ObservationSets = ()
    set_width: int = 0
    max_log_std: float | None = None

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = encode_sets(obs, self.sets, self.set_width)
        mean = MLP(self.hidden, self.action_size, final_scale=MEAN_INIT_SCALE)(x)
        log_std = self.param("log_std", nn.initializers.constant(self.init_log_std), (self.action_size,))
        if self.max_log_std is not None:
            log_std = jnp.minimum(log_std, self.max_log_std)
        return mean, log_std


class ValueNetwork(nn.Module):
    """obs [..., obs] -> value [...], with its own set encoder where ``sets`` is given."""

    hidden: Sequence[int]
    sets: ObservationSets = ()
    set_width: int = 0

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:
        return MLP(self.hidden, 1)(encode_sets(obs, self.sets, self.set_width))[..., 0]


@struct.dataclass
class PPOParams:
    """The learnable parameters: flax variables of the policy and of the value network."""

    policy: Any
    value: Any


@struct.dataclass
class PolicyParams:
    """What acting needs: observation statistics and the policy's variables."""

    obs_stats: RunningStats
    policy: Any


@dataclasses.dataclass(frozen=True)
class PPONetworks:
    """The two flax modules and the sizes they were built for (static, hashable)."""

    policy: GaussianPolicy
    value: ValueNetwork
    obs_size: int
    action_size: int

    def init(self, key: jax.Array) -> PPOParams:
        """Fresh parameters from PRNG ``key``."""
        key_policy, key_value = jax.random.split(key)
        dummy = jnp.zeros((1, self.obs_size))
        return PPOParams(policy=self.policy.init(key_policy, dummy), value=self.value.init(key_value, dummy))


def make_ppo_networks(
    obs_size: int, action_size: int, hidden: Sequence[int] = (256, 256), init_log_std: float = 0.0,
    sets: ObservationSets = (), set_width: int = 0, max_log_std: float | None = None,
) -> PPONetworks:
    """Policy and value MLPs of ``hidden`` widths for ``obs_size`` inputs, ``action_size``
    actions, the policy's log std capped at ``max_log_std`` (None: not capped); with ``sets``
    (``Env.observation_sets``) each first encodes them with items of ``set_width`` features."""
    hidden = tuple(int(width) for width in hidden)
    return PPONetworks(
        policy=GaussianPolicy(hidden, action_size, init_log_std, sets, set_width, max_log_std),
        value=ValueNetwork(hidden, sets, set_width),
        obs_size=obs_size,
        action_size=action_size,
    )


def gaussian_log_prob(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """log N(action; mean, exp(log_std)) summed over the action axis: [..., act] -> [...]."""
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * LOG_2PI, axis=-1)


def gaussian_entropy(log_std: jax.Array) -> jax.Array:
    """Entropy of the diagonal Gaussian, summed over the action axis: [act] -> []."""
    return jnp.sum(log_std + 0.5 * (LOG_2PI + 1.0))


def sample_action(mean: jax.Array, log_std: jax.Array, key: jax.Array) -> jax.Array:
    """An unclipped sample u ~ N(mean, exp(log_std)): [..., act]."""
    return mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)


def policy_forward(networks: PPONetworks, params: PolicyParams, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(mean [..., act], log_std [act]) for raw ``obs`` [..., obs], normalised with ``params``."""
    return networks.policy.apply(params.policy, normalize(params.obs_stats, obs))


def make_inference_fn(networks: PPONetworks) -> Callable[[PolicyParams, jax.Array, jax.Array, bool], jax.Array]:
    """``act(params, obs [..., obs], key, deterministic) -> action [..., act]`` in [-1, 1].

    ``params`` is a ``PolicyParams`` (observation statistics and policy variables; see
    ``train.policy_params``); normalisation is applied inside. ``deterministic`` (a Python
    bool, static) returns ``clip(mean)`` and ignores ``key``; otherwise a clipped sample.
    """

    def act(params: PolicyParams, obs: jax.Array, key: jax.Array, deterministic: bool = False) -> jax.Array:
        mean, log_std = policy_forward(networks, params, obs)
        action = mean if deterministic else sample_action(mean, log_std, key)
        return jnp.clip(action, -1.0, 1.0)

    return act
