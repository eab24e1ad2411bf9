"""The ball_balance task (DESIGN.md §3.3): a Gen3 keeps a ping-pong ball on a plate on its
wrist while joint 1 sweeps the arm past a brick.

Scene, held posture and plate frame: ``ball_balance_scene``. In every 2 ms physics step
(five per 10 ms agent period) the seven motors get, clipped to the Gen3's limits:

* gravity compensation g(q) on every joint (what the arm's own low-level control does);
* joints 1-5 (``action_mode="wrist"``): a PD law ``hold_kp (q_ref - q) + hold_kd (qd_ref -
  qd)`` toward the held posture (gains of about 40 rad/s, critically damped, on each
  joint's inertia at the posture; the last two of the seven gains serve the OSC mode's
  null space only), where joint 1 follows the sweep
  ``q1_ref(t) = A/2 (1 - cos(2 pi t / T))`` (A = ``sweep_amplitude_rad``, T =
  ``sweep_period_s``): it starts at rest, swings out to A at T/2 and back. With the
  defaults (1.2 rad, 10 s) the plate meets the brick at about 1.9 s on the way out;
* joints 6 and 7: the agent's torques ``a * wrist_torque_nm`` (the paper's two wrist
  torques; 6 pitches the plate, 7 rolls it).

``action_mode="osc"`` (beyond the paper) drives all seven joints with the harvest task's OSC
(``mjx_harvest.control.osc_torque``) on the plate's centre. Action [10]:
``[target offset (3), tau_null (7)]``: the OSC target is the plate centre's nominal point on
the sweep (where the held posture at ``q1_ref(t)`` puts it) plus ``a[:3] *
target_offset_m``; the null-space torques are the PD law above toward the nominal posture
on all seven joints (so ``a = 0`` follows the sweep with a level plate, lagging it by
kd v / kp, about 2 cm, as the OSC has no velocity feed-forward) plus ``a[3:] *
tau_null_scale_nm``. So the whole arm can lift or steer the plate around the brick.

``action_mode="wrist_residual"`` (beyond the paper): the wrist torques are the scripted
``pd_clear`` controller's (``ball_balance_baselines``, computed from this agent step's
observation) plus ``residual_scale`` (default 0.2) times the agent's two actions, the sum
clipped to [-1, 1] and scaled as in "wrist"; so ``a = 0`` is ``pd_clear``, and a learner
refines it within a fifth of the torque range (residual policy learning; with the full
range, a CPU trial of SAC lost every ball). The effort term and metric count the summed
action, the torque applied.

Observation, 22 numbers (the paper's list): sin and cos of q6, q7 (4), their velocities
[rad/s] (2), the ball's x, y in the plate frame [m] (2) and their rates [m/s] (2), the
plate's orientation quaternion (w, x, y, z) in the world frame (4) and its time derivative
[1/s] (4), the torques the motors of joints 6 and 7 applied in the last physics step [N m]
(2), the ball's mass [kg] and radius [m] (2).

Reward per agent step, the paper's three terms plus a collision penalty, every raw term in
``metrics``::

    r = w_ball * exp(-k_ball (x^2 + y^2)) - w_tilt * tilt^2 - w_effort * |a|^2
        - r_collision * collision - r_ball_off * ball_off

x, y [m]: the ball in the plate frame; tilt [rad]: the angle between the plate's normal and
the vertical (the example's roll^2 + pitch^2 + yaw^2 to second order, without yaw, which the
sweep turns on purpose); |a|^2 the squared normalised action. The MATLAB example writes the
first term exp(-0.001 (x^2 + y^2)), flat across the plate with x, y in metres; we read its
0.001 per mm^2, so ``k_ball = 1000 /m^2``: 1 at the centre, 0.90 at 1 cm, 0.41 at 3 cm,
0.08 at 5 cm, so the reward prefers the centre. ``r_collision`` and ``r_ball_off`` (default
20 each: the best reward of 20 agent steps) come on top of the reward lost by ending
early; without the second, dropping the ball just before the brick would be the cheaper
way out of a collision, an optimum SAC found in CPU trials.

The brick's top rises ``brick_overlap_m`` (default 1 cm) above the level plate's
underside: a level plate hits it, a pitch of about 1.6 degrees clears it. With the 2.1 cm
of a brick standing on the floor, clearing needs 3.4 degrees for 1.24 s per pass, over
which the ball rolls 0.23 m from rest, further than the plate's half-width: only a timed
throw of the ball gets through (a scripted one did, 30 of 32 episodes), which we judged
beyond the task's intent.

The episode ends when the ball leaves the plate (its centre beyond an edge in x or y, or
below the top surface: ``ball_off``), when the brick touches the plate or any arm capsule
(``collision``, penalised), or after ``episode_s`` (``full_episode`` = 1 in that last step,
the ball still on the plate). ``agent_steps`` is 1 in every step, so that per-episode sums
(``mjx_harvest.evaluate.make_evaluate``) give means such as ``ball_dist_m / agent_steps``.
"""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from mjx_harvest import control, registry
from mjx_harvest.config import TaskConfig, require, traced_defaults
from mjx_harvest.env import State
from mjx_harvest.mjx_env import MjxEnv
from mjx_harvest.envs import ball_balance_baselines
from mjx_harvest.envs import ball_balance_scene as scene
from mjx_harvest.envs.ball_balance_sweep import sweep

NUM_JOINTS = 7
NUM_HELD = 5  # joints 1-5 under the PD law in wrist mode; 6 and 7 are the agent's
ACTION_MODES = ("wrist", "osc", "wrist_residual")


@dataclasses.dataclass(frozen=True)
class BallBalanceConfig(TaskConfig):
    """Static settings and the default traced parameters of the ball_balance task."""

    reward_fields = ("k_ball", "w_ball", "w_tilt", "w_effort", "r_collision", "r_ball_off")

    control_dt_s: float = 0.01
    episode_s: float = 10.0
    action_mode: str = "wrist"
    ball_start_m: float = 0.125  # the ball starts uniform in [-this, this]^2 on the plate
    brick_azimuth_rad: float = 0.6  # joint 1 angle at which the plate is over the brick
    brick_reach_m: float = 0.04  # how far the brick reaches in under the plate's far edge
    brick_overlap_m: float = 0.01  # how far the brick's top rises above the level plate's underside
    # Traced parameters (BallBalanceParams), defaults:
    k_ball: float = 1000.0
    w_ball: float = 1.0
    w_tilt: float = 0.1
    w_effort: float = 0.05
    r_collision: float = 20.0
    r_ball_off: float = 20.0
    wrist_torque_nm: tuple = (2.0, 0.5)
    hold_kp: tuple = (800.0, 1000.0, 400.0, 500.0, 50.0, 40.0, 11.0)
    hold_kd: tuple = (40.0, 50.0, 20.0, 25.0, 2.5, 2.7, 0.76)
    sweep_amplitude_rad: float = 1.2
    sweep_period_s: float = 10.0
    osc_kp: float = 400.0
    osc_kd: float = 40.0
    target_offset_m: float = 0.1
    tau_null_scale_nm: tuple = (5.0, 5.0, 5.0, 5.0, 2.0, 2.0, 0.5)
    residual_scale: float = 0.2

    def check(self) -> None:
        require(self.action_mode in ACTION_MODES, "action_mode", f"one of {ACTION_MODES}", self.action_mode)
        require(self.control_dt_s >= 0.002, "control_dt_s", ">= 0.002 s (one physics step)", self.control_dt_s)
        require(self.episode_s >= self.control_dt_s, "episode_s", f">= control_dt_s ({self.control_dt_s})",
                self.episode_s)
        half = scene.PLATE_HALF_SIZE_M[0]
        require(0 <= self.ball_start_m <= half, "ball_start_m", f"in [0, {half}] m (on the plate)", self.ball_start_m)
        require(self.sweep_period_s > 0, "sweep_period_s", "> 0 s", self.sweep_period_s)
        for name in ("k_ball", "w_ball", "w_tilt", "w_effort", "r_collision", "r_ball_off", "osc_kp", "osc_kd",
                     "target_offset_m", "brick_reach_m", "brick_overlap_m", "residual_scale"):
            require(getattr(self, name) >= 0, name, ">= 0", getattr(self, name))
        for name, size in (("wrist_torque_nm", 2), ("hold_kp", NUM_JOINTS), ("hold_kd", NUM_JOINTS),
                           ("tau_null_scale_nm", NUM_JOINTS)):
            value = getattr(self, name)
            require(len(value) == size and min(value) >= 0, name, f"{size} numbers >= 0", value)


@struct.dataclass
class BallBalanceParams:
    """Traced parameters: reward weights (k_ball in 1/m^2), torque scales [N m], PD gains
    [N m/rad, N m s/rad], the sweep [rad, s], the OSC's gains [1/s^2, 1/s] and scales, and
    the residual mode's share of the wrist torque range."""

    k_ball: jax.Array
    w_ball: jax.Array
    w_tilt: jax.Array
    w_effort: jax.Array
    r_collision: jax.Array
    r_ball_off: jax.Array
    wrist_torque_nm: jax.Array
    hold_kp: jax.Array
    hold_kd: jax.Array
    sweep_amplitude_rad: jax.Array
    sweep_period_s: jax.Array
    osc_kp: jax.Array
    osc_kd: jax.Array
    target_offset_m: jax.Array
    tau_null_scale_nm: jax.Array
    residual_scale: jax.Array


def _quat_rate(quat: jax.Array, omega: jax.Array) -> jax.Array:
    """[4] d quat / dt of the world-frame orientation ``quat`` turning at world ``omega``."""
    w, v = quat[0], quat[1:]
    return 0.5 * jnp.concatenate([-(omega @ v)[None], w * omega + jnp.cross(omega, v)])


class BallBalanceEnv(MjxEnv):
    """Gen3 ball balancing past a brick; see the module docstring."""

    def __init__(self, config: BallBalanceConfig):
        super().__init__(config, scene.build_model(config.brick_azimuth_rad, config.brick_reach_m,
                                                  config.brick_overlap_m))
        m = self.mj_model
        self.plate_body = m.body(scene.PLATE_BODY).id
        self.plate_site = m.site(scene.PLATE_SITE).id
        self.ball_body = m.body(scene.BALL_BODY).id
        self.brick_geom = m.geom(scene.BRICK_GEOM).id
        self.ball_qpos = int(m.jnt_qposadr[m.body_jntadr[self.ball_body]])
        self.ball_qvel = int(m.jnt_dofadr[m.body_jntadr[self.ball_body]])
        self.ball_mass_kg = float(m.body_mass[self.ball_body])
        self.ball_radius_m = float(m.geom_size[m.geom(scene.BALL_GEOM).id, 0])
        self.torque_limit_nm = np.asarray(m.actuator_ctrlrange[:, 1])
        self.hold_qpos = np.asarray(scene.HOLD_QPOS)
        self.plate_home_pos, self.plate_home_mat = self._plate_at_hold()
        self._pd_clear = ball_balance_baselines.pd_clear_policy()

    def _plate_at_hold(self) -> tuple[np.ndarray, np.ndarray]:
        """Plate centre [3] (m) and orientation [3, 3] at HOLD_QPOS (C MuJoCo, float64)."""
        data = mujoco.MjData(self.mj_model)
        data.qpos[:NUM_JOINTS] = self.hold_qpos
        mujoco.mj_kinematics(self.mj_model, data)
        return data.xpos[self.plate_body].copy(), data.xmat[self.plate_body].reshape(3, 3).copy()

    def default_params(self) -> BallBalanceParams:
        return traced_defaults(BallBalanceParams, self.config)

    @property
    def observation_size(self) -> int:
        return 22

    @property
    def action_size(self) -> int:
        return 3 + NUM_JOINTS if self.config.action_mode == "osc" else 2

    def ball_start_qpos(self, offset_xy: jax.Array) -> jax.Array:
        """[7] free-joint qpos of the ball at rest on the level plate, ``offset_xy`` [2] (m)
        from its centre in the plate frame."""
        lift = scene.PLATE_HALF_SIZE_M[2] + self.ball_radius_m
        local = jnp.concatenate([offset_xy, jnp.array([lift])])
        pos = jnp.asarray(self.plate_home_pos, jnp.float32) + jnp.asarray(self.plate_home_mat, jnp.float32) @ local
        return jnp.concatenate([pos, jnp.array([1.0, 0.0, 0.0, 0.0])])

    def reset(self, key: jax.Array, params: BallBalanceParams | None = None) -> State:
        params = self.default_params() if params is None else params
        key, k_ball = jax.random.split(key)
        s = self.config.ball_start_m
        offset = jax.random.uniform(k_ball, (2,), minval=-s, maxval=s)
        qpos = jnp.concatenate([jnp.asarray(self.hold_qpos, jnp.float32), self.ball_start_qpos(offset)])
        data = self.mjx_forward(mjx.make_data(self.model).replace(qpos=qpos))
        zero = jnp.zeros(())
        info = {"key": key, "steps": jnp.zeros((), jnp.int32), "truncated": zero}
        metrics = {name: zero for name in ("ball_reward", "tilt_rad2", "effort", "ball_dist_m", "collision",
                                           "ball_off", "full_episode", "agent_steps", "nan_action")}
        return State(data=data, obs=self._observe(data), reward=zero, done=zero, metrics=metrics, info=info,
                     params=params)

    def ball_on_plate(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """The ball's centre [3] (m) in the plate frame and its rate of change [3] (m/s).

        Reads ``xpos``, ``xmat``, ``cvel`` and ``subtree_com``: call on data whose
        kinematics and velocities describe its qpos and qvel (``_refresh``)."""
        rot = data.xmat[self.plate_body]
        plate_pos = data.xpos[self.plate_body]
        offset = data.xpos[self.ball_body] - plate_pos
        omega = data.cvel[self.plate_body, :3]
        root_com = data.subtree_com[int(self.mj_model.body_rootid[self.plate_body])]
        plate_vel = data.cvel[self.plate_body, 3:] + jnp.cross(omega, plate_pos - root_com)
        ball_vel = data.qvel[self.ball_qvel:self.ball_qvel + 3]
        return rot.T @ offset, rot.T @ (ball_vel - plate_vel - jnp.cross(omega, offset))

    def _refresh(self, data: mjx.Data) -> mjx.Data:
        """Kinematics and velocities of the current qpos, qvel (``mjx.step`` leaves those of
        the state before its last integration)."""
        data = mjx.kinematics(self.model, data)
        return mjx.com_vel(self.model, mjx.com_pos(self.model, data))

    def _observe(self, data: mjx.Data) -> jax.Array:
        q, qd = data.qpos[5:NUM_JOINTS], data.qvel[5:NUM_JOINTS]
        ball, ball_rate = self.ball_on_plate(data)
        quat = data.xquat[self.plate_body]
        quat_rate = _quat_rate(quat, data.cvel[self.plate_body, :3])
        constants = jnp.array([self.ball_mass_kg, self.ball_radius_m])
        return jnp.concatenate([jnp.sin(q), jnp.cos(q), qd, ball[:2], ball_rate[:2], quat, quat_rate,
                                data.ctrl[5:NUM_JOINTS], constants])

    def nominal_posture(self, time_s: jax.Array, params: BallBalanceParams) -> tuple[jax.Array, jax.Array]:
        """The held posture [7] (rad) with joint 1 on the sweep, and its rate [7] (rad/s)."""
        q1, qd1 = sweep(time_s, params)
        q = jnp.asarray(self.hold_qpos, jnp.float32).at[0].add(q1)
        return q, jnp.zeros(NUM_JOINTS).at[0].set(qd1)

    def nominal_plate_pos(self, time_s: jax.Array, params: BallBalanceParams) -> jax.Array:
        """[3] plate centre (m) of the nominal posture: the home point turned by joint 1
        (whose axis is the world's -z through the base)."""
        q1, _ = sweep(time_s, params)
        c, s = jnp.cos(q1), jnp.sin(q1)
        turn = jnp.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        return turn @ jnp.asarray(self.plate_home_pos, jnp.float32)

    def _hold_torque(self, data: mjx.Data, params: BallBalanceParams) -> jax.Array:
        """[7] PD torques (N m) toward the nominal posture at ``data.time``."""
        q_ref, qd_ref = self.nominal_posture(data.time, params)
        q, qd = data.qpos[:NUM_JOINTS], data.qvel[:NUM_JOINTS]
        return params.hold_kp * (q_ref - q) + params.hold_kd * (qd_ref - qd)

    def motor_torque(self, data: mjx.Data, action: jax.Array, params: BallBalanceParams) -> jax.Array:
        """[7] motor torques (N m) for ``action`` (clipped to [-1, 1]) in this physics step."""
        hold = self._hold_torque(data, params)
        if self.config.action_mode != "osc":
            gravity = control.gravity_torque(self.model, data)[:NUM_JOINTS]
            tau = gravity + jnp.concatenate([hold[:NUM_HELD], action * params.wrist_torque_nm])
        else:
            x_des = self.nominal_plate_pos(data.time, params) + action[:3] * params.target_offset_m
            tau_null = hold + action[3:] * params.tau_null_scale_nm
            tau_null = jnp.zeros(self.model.nv).at[:NUM_JOINTS].set(tau_null)
            tau = control.osc_torque(self.model, data, self.plate_site, x_des, tau_null, params.osc_kp,
                                     params.osc_kd)[:NUM_JOINTS]
        return jnp.clip(tau, -self.torque_limit_nm, self.torque_limit_nm)

    def brick_touch(self, data: mjx.Data) -> jax.Array:
        """[] bool: a contact of the brick penetrates in the last physics step."""
        contact = data._impl.contact
        brick = jnp.any(contact.geom == self.brick_geom, axis=-1)
        return jnp.any(brick & (contact.dist < 0))

    def _physics_step(self, data: mjx.Data, action: jax.Array, params: BallBalanceParams) -> mjx.Data:
        return self.mjx_step(data.replace(ctrl=self.motor_torque(data, action, params)))

    def ball_off(self, ball: jax.Array) -> jax.Array:
        """[] bool: the ball's centre ``ball`` [3] (plate frame, m) is off the plate."""
        half_x, half_y, half_z = scene.PLATE_HALF_SIZE_M
        return (jnp.abs(ball[0]) > half_x) | (jnp.abs(ball[1]) > half_y) | (ball[2] < half_z)

    def _tilt_rad(self, data: mjx.Data) -> jax.Array:
        normal = data.xmat[self.plate_body][:, 2]
        return jnp.arctan2(jnp.linalg.norm(normal[:2]), normal[2])

    def base_action(self, state: State) -> jax.Array:
        """[2] ``pd_clear``'s wrist action for one (unbatched) state: the residual mode's a = 0."""
        return self._pd_clear(state.replace(obs=state.obs[None]))[0]

    def guide_action(self, state: State) -> jax.Array:
        """[2] ``pd_clear`` as the agent's action: its wrist action, or 0 in the residual mode."""
        if self.config.action_mode == "osc":
            raise NotImplementedError("ball_balance's osc action mode has no scripted controller to guide "
                                      "training: set guide_envs=0, or action_mode to wrist or wrist_residual")
        if self.config.action_mode == "wrist_residual":
            return jnp.zeros(self.action_size)
        return self.base_action(state)

    def step(self, state: State, action: jax.Array) -> State:
        nan_action = jnp.any(jnp.isnan(action))
        action = jnp.clip(jnp.where(nan_action, 0.0, action), -1.0, 1.0)
        if self.config.action_mode == "wrist_residual":
            action = jnp.clip(self.base_action(state) + state.params.residual_scale * action, -1.0, 1.0)
        params = state.params

        def substep(carry, _):
            data, touched = carry
            data = self._physics_step(data, action, params)
            return (data, touched | self.brick_touch(data)), None

        (data, touched), _ = jax.lax.scan(substep, (state.data, jnp.zeros((), bool)), None, self.substeps)
        data = self._refresh(data)
        ball, _ = self.ball_on_plate(data)
        collision = touched.astype(jnp.float32)
        off = self.ball_off(ball).astype(jnp.float32) * (1 - collision)
        steps = state.info["steps"] + 1
        truncated = ((steps >= self._episode_steps) & (collision + off == 0)).astype(jnp.float32)
        dist = jnp.linalg.norm(ball[:2])
        metrics = {
            "ball_reward": jnp.exp(-params.k_ball * dist**2),
            "tilt_rad2": self._tilt_rad(data) ** 2,
            "effort": jnp.sum(action**2),
            "ball_dist_m": dist,
            "collision": collision,
            "ball_off": off,
            "full_episode": truncated,
            "agent_steps": jnp.ones(()),
            "nan_action": nan_action.astype(jnp.float32),
        }
        reward = (params.w_ball * metrics["ball_reward"] - params.w_tilt * metrics["tilt_rad2"]
                  - params.w_effort * metrics["effort"] - params.r_collision * collision - params.r_ball_off * off)
        info = {**state.info, "steps": steps, "truncated": truncated}
        done = jnp.maximum(jnp.maximum(collision, off), truncated)
        return state.replace(data=data, obs=self._observe(data), reward=reward, done=done, metrics=metrics,
                             info=info)


registry.register("ball_balance", BallBalanceEnv, BallBalanceConfig)
