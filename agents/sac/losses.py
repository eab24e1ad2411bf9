"""SAC losses (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and Applications").

Each loss is a pure function of params and a batch returning ``(loss, metrics)``, ready for
``jax.value_and_grad(..., has_aux=True)``. Observations in the batch are already normalised.
Shapes: B the batch, act the action size; the critics return ``[B, 2]`` (twins).
"""

import jax
import jax.numpy as jnp
from flax import struct

from mjx_harvest.agents.sac.networks import Params, SACNetworks


@struct.dataclass
class Transition:
    """One env step, or n of them (``n_step``) (leaves gain leading axes [B] in a batch).

    obs [obs], action [act], reward [], next_obs [obs] (the episode's true next observation,
    also at a time limit), terminated [] float: 1.0 only when the episode ended for a reason
    other than its time limit, so that bootstrapping stops at terminations and not at
    truncations; ended [] float: 1.0 when the episode ended for any reason (where an n-step
    sum stops); guide_action [act] or None: the task's scripted controller's action at
    ``obs``, kept only where the actor is pulled toward it (SAC's ``bc_target="guide"``).
    """

    obs: jax.Array
    action: jax.Array
    reward: jax.Array
    next_obs: jax.Array
    terminated: jax.Array
    ended: jax.Array
    guide_action: jax.Array | None = None


def soft_bellman_target(
    reward: jax.Array, terminated: jax.Array, next_q: jax.Array, next_log_prob: jax.Array,
    alpha: jax.Array, gamma: float | jax.Array,
) -> jax.Array:
    """``r + gamma (1 - terminated) (min(q1', q2') - alpha log pi(a'|s'))``: [B], next_q [B, 2];
    ``gamma`` a scalar or [B] (an n-step transition's gamma^m)."""
    soft_value = jnp.min(next_q, axis=-1) - alpha * next_log_prob
    return reward + gamma * (1.0 - terminated) * soft_value


def critic_loss(
    critic_params: Params, target_critic_params: Params, actor_params: Params,
    networks: SACNetworks, batch: Transition, key: jax.Array, alpha: jax.Array, gamma: float | jax.Array,
    reward_scale: float = 1.0,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Twin-critic soft Bellman error: ``sum over twins of 0.5 mean_B (Q_i(s, a) - y)^2``.

    ``y`` (no gradient) uses a fresh action ``a' ~ pi(.|s')`` and the target critics; the
    reward is multiplied by ``reward_scale``; ``gamma`` a scalar or [B] (``soft_bellman_target``).
    """
    next_action, next_log_prob = networks.sample(actor_params, batch.next_obs, key)
    next_q = networks.q(target_critic_params, batch.next_obs, next_action)
    target = soft_bellman_target(reward_scale * batch.reward, batch.terminated, next_q,
                                 next_log_prob, alpha, gamma)
    target = jax.lax.stop_gradient(target)
    q = networks.q(critic_params, batch.obs, batch.action)  # [B, 2]
    loss = 0.5 * jnp.sum(jnp.mean((q - target[:, None]) ** 2, axis=0))
    return loss, {"critic_loss": loss, "q_mean": jnp.mean(q), "target_q_mean": jnp.mean(target)}


def actor_loss(
    actor_params: Params, critic_params: Params, networks: SACNetworks, obs: jax.Array,
    key: jax.Array, alpha: jax.Array, data_action: jax.Array, bc_weight: float | jax.Array = 0.0,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """``mean_B (alpha log pi(a|s) - min(Q1, Q2)(s, a))`` with ``a ~ pi(.|s)`` reparameterised,
    plus ``bc_weight`` times the behaviour-cloning term ``mean_B |mode(s) - a_data|^2``, which
    holds the deterministic action near ``data_action`` for those states: the actions the
    buffer holds (TD3+BC's term, Fujimoto & Gu 2021) or a teacher's actions there
    (kickstarting's, Schmitt et al. 2018).

    obs [B, obs], data_action [B, act], bc_weight a scalar. Metrics carry ``log_prob`` (the
    batch mean) for the temperature loss.
    """
    action, log_prob = networks.sample(actor_params, obs, key)
    min_q = jnp.min(networks.q(critic_params, obs, action), axis=-1)
    bc = jnp.mean(jnp.sum((networks.mode(actor_params, obs) - data_action) ** 2, axis=-1))
    loss = jnp.mean(alpha * log_prob - min_q) + bc_weight * bc
    return loss, {"actor_loss": loss, "bc_loss": bc, "log_prob": jnp.mean(log_prob),
                  "entropy": -jnp.mean(log_prob)}


def alpha_loss(
    log_alpha: jax.Array, log_prob: jax.Array, target_entropy: float
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """``mean(-alpha (log pi + target_entropy))`` with alpha = exp(log_alpha), log_prob fixed.

    Its gradient in ``log_alpha`` is negative (alpha grows) while the policy's entropy
    ``-log_prob`` is below ``target_entropy``, positive (alpha shrinks) while above.
    """
    alpha = jnp.exp(log_alpha)
    loss = jnp.mean(-alpha * jax.lax.stop_gradient(log_prob + target_entropy))
    return loss, {"alpha_loss": loss, "alpha": alpha}


def soft_update(target: Params, online: Params, tau: float) -> Params:
    """Polyak averaging ``(1 - tau) target + tau online``, leaf by leaf."""
    return jax.tree.map(lambda t, o: (1.0 - tau) * t + tau * o, target, online)
