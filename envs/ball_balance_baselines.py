"""The ball_balance task's classical baseline.

``pd``: a hand-tuned cascade on the two wrist joints, from the observation alone. The
outer loop turns the ball's offset and rate on the plate into a target plate tilt that
rolls it back to the centre; the inner loop is a PD law on joints 6 and 7 toward the held
posture plus that tilt::

    q6_target = q6_hold - (tilt_per_m * x + tilt_per_mps * xdot)
    q7_target = q7_hold - (tilt_per_m * y + tilt_per_mps * ydot)
    tau = kp (q_target - q) - kd qdot,        action = tau / wrist_torque_nm

At the held posture a positive q6 lowers the plate's far edge (+x) and a positive q7 its
+y edge, hence the minus signs. Gains: the outer loop makes the ball a critically damped
second-order system of about 2 rad/s (a rolling shell accelerates at 3/5 g per radian of
tilt: tilt_per_m = 4 / (0.6 g), tilt_per_mps the same over 1 s); the inner loop closes at
about 30 rad/s on the wrist inertias at the held posture (0.045 and 0.0126 kg m^2,
kp = I 30^2, kd = 2 I 30). The plate stays near level, so the sweep carries it into the
brick: this is the baseline that shows the brick matters.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mjx_harvest.env import State
from mjx_harvest.envs.ball_balance_scene import HOLD_QPOS
from mjx_harvest.envs.harvest_baselines import Baseline

GRAVITY_MPS2 = 9.81
ROLL_ACCEL_PER_RAD = 0.6 * GRAVITY_MPS2  # m/s^2 per rad of tilt for a thin shell, I = 2/3 m r^2


class PDGains(NamedTuple):
    """The cascade's gains: outer [rad/m], [rad s/m]; inner [2] N m/rad, [2] N m s/rad."""

    tilt_per_m: float = 4.0 / ROLL_ACCEL_PER_RAD
    tilt_per_mps: float = 4.0 / ROLL_ACCEL_PER_RAD
    kp: tuple = (40.5, 11.3)
    kd: tuple = (2.7, 0.76)


def pd_policy(gains: PDGains = PDGains()):
    """A batched policy: states [B] -> wrist actions [B, 2] of the cascade above."""
    hold = jnp.asarray(HOLD_QPOS[5:], jnp.float32)
    kp, kd = jnp.asarray(gains.kp), jnp.asarray(gains.kd)

    def policy(state: State) -> jax.Array:
        obs = state.obs
        q = jnp.arctan2(obs[:, 0:2], obs[:, 2:4])
        qd, ball, ball_rate = obs[:, 4:6], obs[:, 6:8], obs[:, 8:10]
        target = hold - (gains.tilt_per_m * ball + gains.tilt_per_mps * ball_rate)
        tau = kp * (target - q) - kd * qd
        return jnp.clip(tau / state.params.wrist_torque_nm, -1.0, 1.0)

    return policy


def baselines(action_size: int) -> dict[str, Baseline]:
    """The baselines by name: ``pd`` in the wrist action mode (2 actions), none for OSC."""
    return {"pd": Baseline(pd_policy(), {})} if action_size == 2 else {}

