"""PPO's losses: generalised advantage estimation and the clipped surrogate objective."""

from typing import Any

import jax
import jax.numpy as jnp

from mjx_harvest.agents.ppo.networks import PPONetworks, PPOParams, gaussian_entropy, gaussian_log_prob


def compute_gae(
    rewards: jax.Array,
    values: jax.Array,
    next_values: jax.Array,
    terminations: jax.Array,
    truncations: jax.Array,
    gamma: float,
    lam: float,
) -> tuple[jax.Array, jax.Array]:
    """Advantages and value targets by GAE(gamma, lam), a reverse ``lax.scan`` over time.

    Args:
      rewards: [T, B] reward of step t.
      values: [T, B] V(obs_t), the observation the action was taken in.
      next_values: [T, B] V of the observation the step led to, *before* any auto-reset
        (AutoReset's ``info['final_obs']``), so that a time-limit end bootstraps from the
        value of where the episode was cut rather than counting as a termination.
      terminations: [T, B] 1.0 where the episode ended for real (no value after it).
      truncations: [T, B] 1.0 where it was cut by a time limit (the value goes on).
      gamma, lam: discount and GAE lambda.

    Returns:
      (advantages [T, B], returns [T, B]) with returns = advantages + values.

    ``delta_t = r_t + gamma (1 - term_t) next_value_t - value_t`` and
    ``A_t = delta_t + gamma lam (1 - end_t) A_{t+1}`` with ``end_t = max(term_t, trunc_t)``:
    the trace stops at every episode end, and after the last step of the rollout
    (``A_T = 0``), where ``next_value`` is the bootstrap.
    """
    ends = jnp.maximum(terminations, truncations)
    deltas = rewards + gamma * (1.0 - terminations) * next_values - values

    def backward(advantage, step):
        delta, end = step
        advantage = delta + gamma * lam * (1.0 - end) * advantage
        return advantage, advantage

    _, advantages = jax.lax.scan(backward, jnp.zeros_like(values[0]), (deltas, ends), reverse=True)
    return advantages, advantages + values


def clipped_surrogate(ratio: jax.Array, advantages: jax.Array, clip_eps: float) -> jax.Array:
    """PPO's per-sample objective to maximise: min(r A, clip(r, 1 - eps, 1 + eps) A). [N] -> [N]."""
    return jnp.minimum(ratio * advantages, jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * advantages)


def value_loss(
    values: jax.Array, old_values: jax.Array, returns: jax.Array, clip_eps: float, value_clip: bool
) -> jax.Array:
    """[] mean of 0.5 (V - R)^2; with ``value_clip`` the larger of it and of the error of V
    kept within ``clip_eps`` of ``old_values`` (as in baselines' PPO2)."""
    unclipped = (values - returns) ** 2
    if value_clip:
        clipped = old_values + jnp.clip(values - old_values, -clip_eps, clip_eps)
        unclipped = jnp.maximum(unclipped, (clipped - returns) ** 2)
    return 0.5 * jnp.mean(unclipped)


def ppo_loss(
    params: PPOParams,
    networks: PPONetworks,
    batch: dict[str, jax.Array],
    clip_eps: float,
    value_clip: bool,
    entropy_coef: float,
    value_coef: float,
    normalize_advantages: bool = True,
) -> tuple[jax.Array, dict[str, Any]]:
    """The loss to minimise on one minibatch, and its metrics.

    ``batch`` holds [N, ...] arrays: ``obs`` [N, obs] (already normalised), ``action``
    [N, act] (the unclipped Gaussian samples), ``log_prob`` [N] and ``value`` [N] of the
    policy that acted, ``advantage`` [N] and ``return`` [N].

    loss = -mean(clipped surrogate) + value_coef * value loss - entropy_coef * entropy.
    """
    mean, log_std = networks.policy.apply(params.policy, batch["obs"])
    log_prob = gaussian_log_prob(mean, log_std, batch["action"])
    log_ratio = log_prob - batch["log_prob"]
    ratio = jnp.exp(log_ratio)
    advantages = batch["advantage"]
    if normalize_advantages:
        advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    policy_loss = -jnp.mean(clipped_surrogate(ratio, advantages, clip_eps))

    values = networks.value.apply(params.value, batch["obs"])
    v_loss = value_loss(values, batch["value"], batch["return"], clip_eps, value_clip)
    entropy = gaussian_entropy(log_std)
    loss = policy_loss + value_coef * v_loss - entropy_coef * entropy
    metrics = {
        "loss": loss,
        "policy_loss": policy_loss,
        "value_loss": v_loss,
        "entropy": entropy,
        # Schulman's low-variance estimator of KL(old || new): E[(r - 1) - log r].
        "approx_kl": jnp.mean((ratio - 1.0) - log_ratio),
        "clip_fraction": jnp.mean((jnp.abs(ratio - 1.0) > clip_eps).astype(jnp.float32)),
    }
    return loss, metrics
