"""The ball_balance task's classical baselines.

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

``pd_clear``: the same cascade, scheduled by the sweep's phase so that it clears the brick
and keeps the ball; it shows the task is feasible. Numbers for the default scene and sweep
(A = 1.2 rad, T = 10 s), measured with C MuJoCo along the nominal sweep:

* the brick window: a level plate touches the brick while q1 is in [0.37, 0.83] rad (1.88 to
  3.13 s on the way out, 6.87 to 8.12 s on the way back); pitching the far edge up by
  0.028 rad (a q6 offset of -0.028) clears it all the way, 0.025 rad does not;
* the sweep time t is read from the observation, not a clock: q1 = -(the plate's heading)
  from its quaternion, t = (T / 2 pi) arccos(1 - 2 q1 / A) on the way out (world yaw rate
  < 0), T - that on the way back (``sweep_time_s``);
* the pass: the window widened by ``margin_s`` = 0.15 s on each side (2h = 1.55 s), in
  which the plate is pitched up by ``pitch_rad`` = 0.036 rad (the ball then accelerates
  toward -x at a_p = 0.6 g 0.036 = 0.21 m/s^2). A ball starting the pass at rest rolls
  a_p (2h)^2 / 2 = 0.25 m in it, more than the plate's width, so the ball is *thrown* up the
  slope instead: its reference enters the pass at +a_p h = 0.16 m/s toward +x, turns at the
  middle a_p h^2 / 2 = 6 cm further out (a quarter of the roll from rest) and leaves as
  fast toward -x. Before the pass the far edge is lowered (``pre_accel_ratio`` 2: 0.072 rad) for
  a_p h / (2 a_p) = 0.39 s to give the ball that speed; after it the mirror image stops it;
* the rest point: ``rest_x_m`` = -0.04 m around each pass (so the whole excursion, about
  9.5 cm, stays on the plate), blended to the centre over ``lead_s`` = 0.8 s beyond, so
  that between and after the passes the ball sits at the centre, where the reward is;
* the way back is the way out mirrored in time (t -> T - t; the rate changes sign).

The brief's simpler schedule (the ball's set point at +8 cm before each pass, a fixed
0.036 rad pitch through it without ball feedback in x, the centre after) also got through
in a CPU trial (30 of 32 episodes, losing the two balls that start at the far edge): the
sweep's centrifugal pull (0.6 w^2 r, about 0.06 m/s^2 at mid-pass, not modelled here) cuts
the roll from rest to about 16 cm; the throw leaves the ball a wider margin (in the passes
it stays within -0.05 to +0.075 m) and more reward.

The control law around that reference (x_ref, v_ref, a_ref)::

    pitch = -a_ref / (0.6 g) + tilt_per_m (x - x_ref) + tilt_per_mps (xdot - v_ref)
    roll  = tilt_per_m y + tilt_per_mps ydot
    in the pass: pitch >= min_pitch_rad (0.031 rad), |roll| <= max_roll_rad (0.03 rad)
    bound = max_tilt_rad (0.1 rad) min(1, t / start_ramp_s (0.6 s))
    q_target = q_hold - clip((pitch, roll), +-bound); the inner PD as ``pd``

with the outer loop at 3 rad/s, critically damped (tilt_per_m = 9 / (0.6 g), tilt_per_mps
= 6 / (0.6 g)), so that a ball starting anywhere reaches the rest point before the first
pass. Why the bounds: the pitch floor keeps the clearance whatever the feedback asks; a
rolled plate lowers a corner toward the brick; a fast pitch flings the ball outward (the
pitch axis, joint 6, is 0.33 m behind the plate's centre, and the plate's turn spins the
rolling ball up), so the tilt is bounded, and at the start, where a ball may rest within a
millimetre or two of an edge, the bound grows from 0 with the sweep time read from the
observation (in the first two agent steps the yaw rate's sign still reads as the way back,
t = T, so the bound is full there; it ramps from 0.03 s). Without the ramp 2 of 64 balls,
starting within 2 mm of the far edge, left the plate in the first 0.1 s; ramping over
0.3 s still lost one of them, 0.6 s none. Ramping on min(t, T - t) instead (so that the
time's misreading at the start does not matter) loses as many balls, starting 4 mm from
the +y edge, which the sweep's own start pushes outward and a slowly rolling plate cannot
hold. Other margins found in CPU trials (64 episodes): a margin of 0.08 s collides on the
way back (the wrist cannot swing from -0.072 to +0.036 rad in time), 0.11 s does not;
pitch 0.031 rad with a floor of 0.027 still clears. What it still loses (3 of 256
episodes): balls starting within 2 mm of an edge (or on it), off in the first 0.06 s.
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


def _wrist_reading(obs: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """From observations [B, 22]: wrist angles q6, q7 [B, 2] (rad) and rates (rad/s), the
    ball's x, y on the plate [B, 2] (m) and rates (m/s)."""
    return jnp.arctan2(obs[:, 0:2], obs[:, 2:4]), obs[:, 4:6], obs[:, 6:8], obs[:, 8:10]


def _inner_loop(tilt: jax.Array, obs: jax.Array, gains: PDGains, params) -> jax.Array:
    """The inner PD law toward the held posture tilted by ``tilt`` [B, 2] (rad; pitch, roll):
    wrist actions [B, 2] in [-1, 1]."""
    q, qd, _, _ = _wrist_reading(obs)
    hold = jnp.asarray(HOLD_QPOS[5:], jnp.float32)
    tau = jnp.asarray(gains.kp) * (hold - tilt - q) - jnp.asarray(gains.kd) * qd
    return jnp.clip(tau / params.wrist_torque_nm, -1.0, 1.0)


def pd_policy(gains: PDGains = PDGains()):
    """A batched policy: states [B] -> wrist actions [B, 2] of the cascade above."""

    def policy(state: State) -> jax.Array:
        _, _, ball, ball_rate = _wrist_reading(state.obs)
        return _inner_loop(gains.tilt_per_m * ball + gains.tilt_per_mps * ball_rate, state.obs, gains, state.params)

    return policy


class ClearSchedule(NamedTuple):
    """``pd_clear``'s schedule (module docstring): joint 1's angles [rad] between which a
    level plate touches the brick, the pitch-up margin on each side [s], the pass pitch and
    its floor [rad], the roll bound in the pass [rad], the throw's acceleration ratio, the
    ball's rest point [m] around a pass and the blend to the centre [s], the tilt bound [rad]
    and its ramp from 0 at the start of the sweep [s]."""

    pass_q1_rad: tuple = (0.37, 0.83)
    margin_s: float = 0.15
    pitch_rad: float = 0.036
    min_pitch_rad: float = 0.031
    max_roll_rad: float = 0.03
    pre_accel_ratio: float = 2.0
    rest_x_m: float = -0.04
    lead_s: float = 0.8
    max_tilt_rad: float = 0.1
    start_ramp_s: float = 0.6


# The outer loop at 3 rad/s, critically damped: 9 / (0.6 g) rad/m, 6 / (0.6 g) rad s/m.
CLEAR_GAINS = PDGains(tilt_per_m=9.0 / ROLL_ACCEL_PER_RAD, tilt_per_mps=6.0 / ROLL_ACCEL_PER_RAD)


def sweep_angle_time_s(q1: jax.Array, params) -> jax.Array:
    """Time [s] at which the way out of the sweep reaches joint 1 angle ``q1`` [rad]."""
    amplitude = jnp.maximum(params.sweep_amplitude_rad, 1e-6)
    phase = jnp.arccos(jnp.clip(1 - 2 * q1 / amplitude, -1.0, 1.0))
    return phase * params.sweep_period_s / (2 * jnp.pi)


def sweep_time_s(obs: jax.Array, params) -> jax.Array:
    """[B] the time on the sweep [s] from the observed plate quaternion and its rate: joint 1
    turns the plate about the world's -z, so q1 = -heading, and the sign of the world yaw
    rate tells the way out (t < T/2) from the way back."""
    w, x, y, z = (obs[:, 10 + i] for i in range(4))
    wd, xd, yd, zd = (obs[:, 14 + i] for i in range(4))
    q1 = -jnp.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))
    yaw_rate = 2 * (w * zd - z * wd + x * yd - y * xd)
    out = sweep_angle_time_s(q1, params)
    return jnp.where(yaw_rate <= 0, out, params.sweep_period_s - out)


def _throw(u: jax.Array, half: jax.Array, a_pass: jax.Array, a_pre: jax.Array):
    """The throw at ``u`` [s] from the pass centre: offset [m] from the rest point, its
    derivative in u [m/s] and acceleration [m/s^2], and whether the plate is pitched up."""
    v_in = a_pass * half
    pre = v_in / jnp.maximum(a_pre, 1e-6)
    passing, pre_phase = u < half, (u >= half) & (u < half + pre)
    w_pass, w_pre = half - u, half + pre - u
    offset = jnp.where(passing, 0.5 * a_pre * pre**2 + v_in * w_pass - 0.5 * a_pass * w_pass**2,
                       jnp.where(pre_phase, 0.5 * a_pre * w_pre**2, 0.0))
    slope = jnp.where(passing, a_pass * w_pass - v_in, jnp.where(pre_phase, -a_pre * w_pre, 0.0))
    accel = jnp.where(passing, -a_pass, jnp.where(pre_phase, a_pre, 0.0))
    return offset, slope, accel, passing


def _rest_point(u: jax.Array, begin: jax.Array, schedule: ClearSchedule):
    """The rest point [m], its derivative in u [m/s] and second derivative [m/s^2]: rest_x_m
    within ``begin`` [s] of the pass centre, a raised cosine to 0 over lead_s beyond."""
    phase = jnp.pi * jnp.clip((u - begin) / schedule.lead_s, 0.0, 1.0)
    blending = (phase > 0) & (phase < jnp.pi)
    k = jnp.pi / schedule.lead_s
    half_rest = 0.5 * schedule.rest_x_m
    return (half_rest * (1 + jnp.cos(phase)), jnp.where(blending, -half_rest * k * jnp.sin(phase), 0.0),
            jnp.where(blending, -half_rest * k**2 * jnp.cos(phase), 0.0))


def ball_reference(t: jax.Array, params, schedule: ClearSchedule):
    """The ball's reference along the plate's x at sweep time ``t`` [s]: position [m], rate
    [m/s], acceleration [m/s^2], and whether the plate must be pitched up. Built for the way
    out and mirrored in time on the way back (t -> T - t, the rate changing sign)."""
    start, end = (sweep_angle_time_s(jnp.asarray(q), params) + sign * schedule.margin_s
                  for q, sign in zip(schedule.pass_q1_rad, (-1, 1)))
    half = (end - start) / 2
    back = t > params.sweep_period_s / 2
    s = jnp.where(back, params.sweep_period_s - t, t) - (start + half)
    u = jnp.abs(s)
    a_pass = ROLL_ACCEL_PER_RAD * schedule.pitch_rad
    a_pre = schedule.pre_accel_ratio * a_pass
    offset, slope, accel, passing = _throw(u, half, a_pass, a_pre)
    rest, rest_slope, rest_accel = _rest_point(u, half + a_pass * half / jnp.maximum(a_pre, 1e-6), schedule)
    rate = (slope + rest_slope) * jnp.sign(s) * jnp.where(back, -1.0, 1.0)
    return rest + offset, rate, accel + rest_accel, passing


def pd_clear_policy(gains: PDGains = CLEAR_GAINS, schedule: ClearSchedule = ClearSchedule()):
    """A batched policy: states [B] -> wrist actions [B, 2] of the scheduled cascade."""

    def policy(state: State) -> jax.Array:
        obs = state.obs
        _, _, ball, ball_rate = _wrist_reading(obs)
        t = sweep_time_s(obs, state.params)
        x_ref, v_ref, a_ref, passing = ball_reference(t, state.params, schedule)
        pitch = (-a_ref / ROLL_ACCEL_PER_RAD + gains.tilt_per_m * (ball[:, 0] - x_ref)
                 + gains.tilt_per_mps * (ball_rate[:, 0] - v_ref))
        pitch = jnp.where(passing, jnp.maximum(pitch, schedule.min_pitch_rad), pitch)
        roll = gains.tilt_per_m * ball[:, 1] + gains.tilt_per_mps * ball_rate[:, 1]
        roll = jnp.where(passing, jnp.clip(roll, -schedule.max_roll_rad, schedule.max_roll_rad), roll)
        bound = schedule.max_tilt_rad * jnp.clip(t / jnp.maximum(schedule.start_ramp_s, 1e-6), 0.0, 1.0)[:, None]
        tilt = jnp.clip(jnp.stack([pitch, roll], axis=-1), -bound, bound)
        return _inner_loop(tilt, obs, gains, state.params)

    return policy


def baselines(env) -> dict[str, Baseline]:
    """The baselines of ``env`` (a ball_balance env) by name: ``pd`` and ``pd_clear`` in the
    wrist action mode, none in the others (their actions mean something else)."""
    if env.config.action_mode != "wrist":
        return {}
    return {"pd": Baseline(pd_policy(), {}), "pd_clear": Baseline(pd_clear_policy(), {})}

