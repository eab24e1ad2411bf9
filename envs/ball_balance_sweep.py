"""The ball_balance task's prescribed sweep of joint 1, q1(t) = A/2 (1 - cos(2 pi t / T))
(A = ``params.sweep_amplitude_rad``, T = ``params.sweep_period_s``): its angle, rate and
acceleration at a time, and the inverse on the way out. Shared by the env, which drives
joint 1 along it, and the scripted ``pd_clear``, which reads its phase."""

import jax
import jax.numpy as jnp


def sweep(time_s: jax.Array, params) -> tuple[jax.Array, jax.Array]:
    """Joint 1's prescribed angle [rad] and rate [rad/s] at ``time_s``: a raised cosine."""
    omega = 2 * jnp.pi / params.sweep_period_s
    half = params.sweep_amplitude_rad / 2
    return half * (1 - jnp.cos(omega * time_s)), half * omega * jnp.sin(omega * time_s)


def sweep_accel(time_s: jax.Array, params) -> jax.Array:
    """Joint 1's prescribed acceleration [rad/s^2] at ``time_s``."""
    omega = 2 * jnp.pi / params.sweep_period_s
    return params.sweep_amplitude_rad / 2 * omega**2 * jnp.cos(omega * time_s)


def sweep_angle_time_s(q1: jax.Array, params) -> jax.Array:
    """Time [s] at which the way out of the sweep reaches joint 1 angle ``q1`` [rad]."""
    amplitude = jnp.maximum(params.sweep_amplitude_rad, 1e-6)
    phase = jnp.arccos(jnp.clip(1 - 2 * q1 / amplitude, -1.0, 1.0))
    return phase * params.sweep_period_s / (2 * jnp.pi)
