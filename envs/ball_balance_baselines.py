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
and keeps the ball near the centre; it shows the task is feasible. Numbers for the default
scene and sweep (A = 1.2 rad, T = 10 s), measured with C MuJoCo along the nominal sweep:

* the brick window: a level plate touches the brick while q1 is in [0.37, 0.83] rad (1.88 to
  3.13 s on the way out, 6.87 to 8.12 s on the way back); pitching the far edge up by
  0.028 rad (a q6 offset of -0.028) clears it along the nominal sweep, 0.025 rad does not;
  under the arm's own tracking lag the plate needs more: a pitch floor of 0.032 rad got
  through every CPU trial, 0.031 collided in 27 of 32 episodes, so the floor is 0.034;
* the sweep time t is read from the observation, not a clock: q1 = -(the plate's heading)
  from its quaternion, t = (T / 2 pi) arccos(1 - 2 q1 / A) on the way out (world yaw rate
  < 0), T - that on the way back (``sweep_time_s``; near the turn at T/2, where the rate
  is about 0, either reading may come, and nothing there depends on which);
* the sweep's own pull (``sweep_tilt_rad``): the plate, r = 0.659 m from joint 1's axis,
  accelerates toward the axis at r q1'^2 and along -y at r q1'' (plate frame), which rolls
  the ball the other way at 3/5 of that; a tilt by a / g cancels it (up to 0.01 rad of
  pitch at mid-pass and 0.016 rad of roll at the ends of the sweep; without it the ball sat
  0.8 cm off the centre between the passes);
* the pass: the window widened by ``margin_s`` = 0.11 s on each side (2h = 1.47 s), in
  which the ball's reference accelerates toward -x at ``pass_accel_mps2`` = 0.15 m/s^2
  (a pitch of 0.026 rad plus the sweep's 0.008 to 0.009, at the floor). A ball starting
  the pass at rest would roll a (2h)^2 / 2 = 16 cm in it, so the ball is *thrown* up the
  slope instead, centred: it enters the pass at -c = -a h^2 / 4 = -2.0 cm moving toward +x
  at a h = 0.11 m/s, turns at +c in the middle and leaves at -c as fast toward -x. Before
  the pass a swing from rest at the centre (``swing_accel_mps2`` = 0.55 m/s^2 toward -x,
  then toward +x) gives it that speed, reaching -(c + (a h)^2 / (2 a_s)) = -3.1 cm at its
  farthest; after the pass the mirror image brings it back to rest at the centre;
* the wrist's lag: the inner loop follows a tilt step in about 0.07 s (``lead_s``), so the
  feed-forward tilts (of the reference's acceleration and of the sweep's pull) are those
  of t + lead_s (CPU, 32 episodes: mean distance 1.84 cm without the lead, 1.70 cm with
  it); the pitch floor holds at t;
* the start: the ball starts anywhere within 12.5 cm of the centre, so until ``start_s`` =
  0.9 s (before the first swing) the outer loop runs at ``start_boost`` = 1.5 times its
  bandwidth (4.5 rad/s; 1.84 cm to 1.68 cm); at that bandwidth in the passes the feedback
  drove the pitch about and the plate hit the brick in 31 of 32 episodes;
* the way back is the way out mirrored in time (t -> T - t; the rate changes sign).

The control law around that reference (x_ref, v_ref, a_ref)::

    pitch = pitch_sweep - a_ref / (0.6 g) + tilt_per_m (x - x_ref) + tilt_per_mps (xdot - v_ref)
    roll  = roll_sweep + tilt_per_m y + tilt_per_mps ydot
    in the pass: pitch >= min_pitch_rad (0.034 rad), |roll| <= max_roll_rad (0.03 rad)
    bound = max(max_tilt_rad (0.1 rad) min(1, t / start_ramp_s (0.6 s)), |sweep tilt| + 0.002)
    q_target = q_hold - clip((pitch, roll), +-bound); the inner PD as ``pd``

with the outer loop at 3 rad/s, critically damped (tilt_per_m = 9 / (0.6 g), tilt_per_mps
= 6 / (0.6 g)). Why the bounds: the pitch floor keeps the clearance whatever the feedback
asks; a rolled plate lowers a corner toward the brick; a fast pitch flings the ball outward
(the pitch axis, joint 6, is 0.33 m behind the plate's centre, and the plate's turn spins
the rolling ball up), so the tilt is bounded, and at the start, where a ball may rest within
a millimetre or two of an edge, the bound grows from 0 with the sweep time read from the
observation (in the first two agent steps the yaw rate's sign still reads as the way back,
t = T, which the ramp reads as T - t) but never below the sweep's own feed-forward, which
the ball needs from the first step. Ramping over 0.3 s instead of 0.6 lost 1 of 32 balls,
starting at an edge; a ramp on t alone (full in the first two steps, and clipping the
feed-forward) lost 1 to 2 of 64 balls per seed where this loses 0 to 1.

An earlier schedule (rest point at -4 cm around each pass, thrown 9.5 cm out and back, no
feed-forward of the sweep) kept the ball as well (253 of 256 CPU episodes) at 3.4 cm from
the centre on average; this one halves that.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mjx_harvest.env import State
from mjx_harvest.envs.ball_balance_scene import HOLD_QPOS
from mjx_harvest.envs.ball_balance_sweep import sweep, sweep_accel, sweep_angle_time_s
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
    level plate touches the brick, the pitch-up margin on each side [s], the ball's
    acceleration toward -x in the pass [m/s^2], the pitch floor and roll bound in the pass
    [rad], the swing's acceleration [m/s^2], the plate centre's distance from joint 1's axis
    [m], the tilt bound [rad], its ramp from 0 at the start of the sweep [s], how close to
    T a misread start's sweep time comes [s] and the bound's margin over the sweep's
    feed-forward tilt [rad], the feed-forward's lead [s], and until when [s] and by what
    factor the outer loop's bandwidth is raised at the start."""

    pass_q1_rad: tuple = (0.37, 0.83)
    margin_s: float = 0.11
    pass_accel_mps2: float = 0.15
    min_pitch_rad: float = 0.034
    max_roll_rad: float = 0.03
    swing_accel_mps2: float = 0.55
    plate_radius_m: float = 0.659
    max_tilt_rad: float = 0.1
    start_ramp_s: float = 0.6
    misread_s: float = 0.05
    tilt_floor_rad: float = 0.002
    lead_s: float = 0.07
    start_s: float = 0.9
    start_boost: float = 1.5


# The outer loop at 3 rad/s, critically damped: 9 / (0.6 g) rad/m, 6 / (0.6 g) rad s/m.
CLEAR_GAINS = PDGains(tilt_per_m=9.0 / ROLL_ACCEL_PER_RAD, tilt_per_mps=6.0 / ROLL_ACCEL_PER_RAD)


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


def sweep_tilt_rad(t: jax.Array, params, schedule: ClearSchedule) -> jax.Array:
    """[B, 2] the (pitch, roll) [rad] that cancels the sweep's pull on the ball at sweep time
    ``t`` [s]: the plate's centripetal r q1'^2 (toward the axis, -x) and tangential r q1''
    (toward -y while q1'' > 0) accelerations push the ball the other way, and a tilt by
    a / g pulls it back as hard (both scaled by the same 3/5 for a rolling shell)."""
    _, rate = sweep(t, params)
    return schedule.plate_radius_m / GRAVITY_MPS2 * jnp.stack([rate**2, sweep_accel(t, params)], axis=-1)


def _swing(u: jax.Array, half: jax.Array, a_pass: float, a_swing: float):
    """The ball's offset [m] along x at ``u`` [s] from the pass centre, its derivative in u
    [m/s] and its second derivative [m/s^2], and whether the plate is in the pass.

    In the pass (u < half) the ball turns at +c = a_pass half^2 / 4 in the middle and is at
    -c on both edges, moving at v = a_pass half; beyond, a swing from rest at 0 brings it
    there: a_swing toward -x for tau1, then toward +x for tau1 + v / a_swing, with
    a_swing tau1^2 = c + v^2 / (2 a_swing) (so it reaches -(c + v^2 / (2 a_swing)) at its
    farthest)."""
    c, v = a_pass * half**2 / 4, a_pass * half
    turn = v / a_swing
    tau1 = jnp.sqrt(c / a_swing + turn**2 / 2)
    w = u - half
    z = jnp.maximum(2 * tau1 + turn - w, 0.0)  # time to the swing's end
    passing, near = u < half, (w >= 0) & (w < tau1 + turn)  # near: the swing's part next to the pass
    phases = [passing, near]  # else the swing's far part, which ends at rest at 0 (z = 0 beyond)
    offset = jnp.select(phases, [c - a_pass * u**2 / 2, -c - v * w + a_swing * w**2 / 2], -a_swing * z**2 / 2)
    slope = jnp.select(phases, [-a_pass * u, -v + a_swing * w], a_swing * z)
    curve = jnp.select(phases, [jnp.full_like(u, -a_pass), jnp.full_like(u, a_swing)], jnp.where(z > 0, -a_swing, 0.0))
    return offset, slope, curve, passing


def ball_reference(t: jax.Array, params, schedule: ClearSchedule):
    """The ball's reference along the plate's x at sweep time ``t`` [s]: position [m], rate
    [m/s], acceleration [m/s^2], and whether the plate must be pitched up. Built for the way
    out and mirrored in time on the way back (t -> T - t, the rate changing sign)."""
    start, end = (sweep_angle_time_s(jnp.asarray(q), params) + sign * schedule.margin_s
                  for q, sign in zip(schedule.pass_q1_rad, (-1, 1)))
    half = (end - start) / 2
    back = t > params.sweep_period_s / 2
    s = jnp.where(back, params.sweep_period_s - t, t) - (start + half)
    offset, slope, curve, passing = _swing(jnp.abs(s), half, schedule.pass_accel_mps2, schedule.swing_accel_mps2)
    return offset, slope * jnp.sign(s) * jnp.where(back, -1.0, 1.0), curve, passing


def tilt_bound_rad(t: jax.Array, sweep_tilt: jax.Array, params, schedule: ClearSchedule) -> jax.Array:
    """The bound [B, 2] on pd_clear's (pitch, roll) [rad] at sweep time ``t`` [B] [s]:
    ``max_tilt_rad`` ramped from 0 over ``start_ramp_s`` from the start of the sweep, and
    never below the sweep's own feed-forward ``sweep_tilt`` [B, 2] plus ``tilt_floor_rad``.
    In the first agent steps the sweep time reads as T (the yaw rate's sign still reads as
    the way back), so a ``t`` within ``misread_s`` of T counts as T - t from the start."""
    since = jnp.where(t > params.sweep_period_s - schedule.misread_s, params.sweep_period_s - t, t)
    ramp = jnp.clip(since / jnp.maximum(schedule.start_ramp_s, 1e-6), 0.0, 1.0)[:, None]
    return jnp.maximum(schedule.max_tilt_rad * ramp, jnp.abs(sweep_tilt) + schedule.tilt_floor_rad)


def pd_clear_policy(gains: PDGains = CLEAR_GAINS, schedule: ClearSchedule = ClearSchedule()):
    """A batched policy: states [B] -> wrist actions [B, 2] of the scheduled cascade."""

    def policy(state: State) -> jax.Array:
        obs = state.obs
        _, _, ball, ball_rate = _wrist_reading(obs)
        t = sweep_time_s(obs, state.params)
        x_ref, v_ref, _, passing = ball_reference(t, state.params, schedule)
        _, _, a_ref, _ = ball_reference(t + schedule.lead_s, state.params, schedule)
        sweep_tilt = sweep_tilt_rad(t + schedule.lead_s, state.params, schedule)
        boost = jnp.where(t < schedule.start_s, schedule.start_boost, 1.0)
        k_x, k_v = gains.tilt_per_m * boost**2, gains.tilt_per_mps * boost
        pitch = (sweep_tilt[:, 0] - a_ref / ROLL_ACCEL_PER_RAD + k_x * (ball[:, 0] - x_ref)
                 + k_v * (ball_rate[:, 0] - v_ref))
        pitch = jnp.where(passing, jnp.maximum(pitch, schedule.min_pitch_rad), pitch)
        roll = sweep_tilt[:, 1] + k_x * ball[:, 1] + k_v * ball_rate[:, 1]
        roll = jnp.where(passing, jnp.clip(roll, -schedule.max_roll_rad, schedule.max_roll_rad), roll)
        bound = tilt_bound_rad(t, sweep_tilt, state.params, schedule)
        tilt = jnp.clip(jnp.stack([pitch, roll], axis=-1), -bound, bound)
        return _inner_loop(tilt, obs, gains, state.params)

    return policy


def baselines(env) -> dict[str, Baseline]:
    """The baselines of ``env`` (a ball_balance env) by name: ``pd`` and ``pd_clear`` in the
    wrist action mode, none in the others (their actions mean something else)."""
    if env.config.action_mode != "wrist":
        return {}
    return {"pd": Baseline(pd_policy(), {}), "pd_clear": Baseline(pd_clear_policy(), {})}

