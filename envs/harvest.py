"""The harvest task (DESIGN.md §3.1): an FR3 under OSC reaches a fruit among branches.

Every agent period (0.5 s) the agent chooses the OSC target and the null-space torques; the
OSC runs at 1 kHz in each 1 ms physics step. The episode ends on harvest (the hand's tool
point within ``harvest_radius_m`` of the fruit's centre), on a collision of the robot with
a branch, a leaf, the floor or itself, or after 10 s. With ``end_on_collision=False`` a
collision does not end it, as in the paper ("Each episode ends after 10 seconds or when the
robot harvests its objective"): the first contact is penalised and counted once, and the
episode goes on, so one episode can count both a collision and a harvest. With
``leaves_collide=False`` a leaf blocks the arm without its contact being a collision.

Observation, 23 numbers: sin q (7), cos q (7), qdot (7) [rad/s], the distance from the tool
point to the fruit [m], and the angle [rad] between the hand's pointing axis and the line
from the tool point to the fruit. The paper (eq. 5) lists exactly these and counts 22; we
keep every listed quantity, so 23 (``observation_size``). With ``observe_fruit=True`` (beyond
the paper) 3 more: the vector from the tool point to the fruit [m, world frame], the other
reading of eq. 5's "Cartesian distance", which tells the agent where the fruit is and not
only how far. With ``observe_time=True`` (beyond the paper) 1 more: the share of the
episode gone, agent steps taken over the episode's agent steps, in [0, 1]; the paper's
agent cannot tell a first moment at some pose from the tenth spent held there by a leaf it
does not see. With ``observe_contact_torque=True`` (beyond the paper) 7 more: the joint
torques [N m] that the contacts exerted in the last constraint solve (the contact rows of
MuJoCo's ``qfrc_constraint``, without joint friction and limits), the external torques the
FR3's joint torque sensors estimate, so that an agent pressed on a leaf it does not see
feels it. With ``observe_stem=True`` (beyond the paper) 3 more: the axis of the fruit's stem
(branch 0's body z axis, world frame, pointing away from the fruit), the one obstacle every
layout puts in the approach, tilted at random where a blind agent cannot see which way.
With ``observe_obstacles=True`` (beyond the paper, whose agent does not see
the canopy) 9 more per branch and leaf, in ``harvest_scene.mocap_names`` order: its centre
relative to the fruit [m] and its body's x and z axes (a branch is a capsule along z, a leaf
a box thinnest along z).

Action, in [-1, 1]: ``[x_desired (3), tau_null (7)]``; with ``null_space=False`` only
``x_desired`` (the paper's "OSC + RL without tau_null"). ``x_desired`` is the OSC target
relative to the fruit: ``fruit + a[:3] * target_offset_m``, so the agent, which sees the
fruit only through distance and angle, plans waypoints around it; ``a = 0`` is the OSC
baseline straight to the fruit. ``tau_null = a[3:] * tau_null_scale_nm``.

Reward per agent step, eq. 7 with raw terms logged in ``metrics``::

    r = -k_t * time_s - k_e * energy_j - r_c * collision + r_s * success

time_s: seconds of this step before the episode ended; energy_j: the mechanical energy the
motors spend, sum_n |tau_n qdot_n| integrated over the 1 ms steps. Eq. 7 writes the power
without the absolute value; we count negative work as no gain (the FR3's drives do not
recuperate), so that lowering the arm is not rewarded, which also matches the magnitude of
the paper's energies. collision and success: 1 in the step where they happen. Beside
them, ``collision_<kind>`` for each of ``harvest_scene.COLLISION_KINDS`` (self, floor,
stem, branch, leaf): 1 in the step of the collision for every kind the robot touched at
its first penetrating contact, so an evaluation can say what the failures hit. The
defaults (k_t 0.3 /s, k_e 0.034 /J, r_c 4.7, r_s 2.3) are the constants that the paper's
Table I pins down (DESIGN.md §3.1).
"""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from mjx_harvest.envs import harvest_scene as scene
from mjx_harvest import control, registry
from mjx_harvest.config import TaskConfig, require, traced_defaults
from mjx_harvest.env import ObservationBlocks, ObservationSets, State
from mjx_harvest.mjx_env import MjxEnv

# FR3 "ready" posture (rad), hand pointing down in front of the base.
HOME_QPOS = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
NUM_JOINTS = 7
OBSTACLE_FEATURES = 9  # per branch and leaf with observe_obstacles: centre (3), x axis (3), z axis (3)
START_CLEARANCE_M = 0.03
MAX_LAYOUT_TRIES = 16


@dataclasses.dataclass(frozen=True)
class HarvestConfig(TaskConfig):
    """Static settings and the default traced parameters of the harvest task."""

    reward_fields = ("k_t", "k_e", "r_c", "r_s")

    control_dt_s: float = 0.5
    episode_s: float = 10.0
    null_space: bool = True
    end_on_collision: bool = True  # False: only a harvest or the time limit ends an episode
    # False (beyond DESIGN.md's reading; the paper's r_c is for crashing "with itself or the
    # environment" and does not say whether a leaf is one): a leaf still blocks the arm, its
    # contacts push back, but touching it is no collision: not penalised, not counted, and it
    # does not end the episode.
    leaves_collide: bool = True
    coriolis: bool = False
    n_branches: int = 3
    n_leaves: int = 4
    fruit_low_m: tuple = (0.4, -0.3, 0.2)
    fruit_high_m: tuple = (0.7, 0.3, 0.6)
    branch_gap_m: tuple = (0.1, 0.2)
    leaf_gap_m: tuple = (0.12, 0.2)
    init_noise_rad: float = 0.05
    # MJX's broad phase: of each collision function's candidate pairs (68 capsule-box, 60
    # capsule-capsule, 16 plane-capsule) only this many, those whose bounding spheres are
    # closest, go to the narrow phase, most of a physics step's cost on the CPU (about 1.6x
    # faster there, README). In crowded states 24 find every kind of penetration that
    # colliding all pairs finds (tests/test_harvest.py; 16 miss some). -1: every pair.
    broad_phase_pairs: int = 24
    observe_fruit: bool = False  # beyond the paper: the agent also sees the tool point's vector to the fruit
    observe_obstacles: bool = False  # beyond the paper: the agent also sees every branch and leaf
    # beyond the paper: the agent also sees how much of the episode has gone, so that a
    # deterministic policy held up where it cannot see why can act otherwise as time passes
    observe_time: bool = False
    # beyond the paper: the agent also feels the joint torques of the contacts holding it
    observe_contact_torque: bool = False
    # beyond the paper: the agent also sees which way the fruit's stem leans (its axis)
    observe_stem: bool = False
    # -1: a new canopy around each episode's fruit. >= 0 (beyond the paper): the canopy this
    # seed draws, the same around every fruit, so a blind agent can learn where it is.
    canopy_seed: int = -1
    # Traced parameters (HarvestParams), defaults:
    k_t: float = 0.3
    k_e: float = 0.034
    r_c: float = 4.7
    r_s: float = 2.3
    kp: float = 25.0
    kd: float = 10.0
    target_offset_m: float = 0.25
    tau_null_scale_nm: tuple = (10.0, 10.0, 10.0, 10.0, 2.0, 2.0, 2.0)
    harvest_radius_m: float = 0.04

    def check(self) -> None:
        require(self.control_dt_s >= 0.001, "control_dt_s", ">= 0.001 s (one physics step)", self.control_dt_s)
        require(self.episode_s >= self.control_dt_s, "episode_s", f">= control_dt_s ({self.control_dt_s})", self.episode_s)
        require(self.n_branches >= 1, "n_branches", ">= 1 (branch 0 is the fruit's stem)", self.n_branches)
        require(self.n_leaves >= 0, "n_leaves", ">= 0", self.n_leaves)
        require(self.canopy_seed >= -1, "canopy_seed", ">= 0, or -1 for a new canopy each episode", self.canopy_seed)
        ok = self.broad_phase_pairs == -1 or self.broad_phase_pairs >= 1
        require(ok, "broad_phase_pairs", ">= 1, or -1 for every pair", self.broad_phase_pairs)
        for name in ("k_t", "k_e", "r_c", "r_s", "kp", "kd", "target_offset_m", "init_noise_rad"):
            require(getattr(self, name) >= 0, name, ">= 0", getattr(self, name))
        require(self.harvest_radius_m > 0, "harvest_radius_m", "> 0 m", self.harvest_radius_m)
        for name, size in (("fruit_low_m", 3), ("fruit_high_m", 3), ("tau_null_scale_nm", NUM_JOINTS)):
            require(len(getattr(self, name)) == size, name, f"{size} numbers", getattr(self, name))
        ok = all(lo <= hi for lo, hi in zip(self.fruit_low_m, self.fruit_high_m))
        require(ok, "fruit_low_m", f"<= fruit_high_m {self.fruit_high_m} per axis", self.fruit_low_m)
        for name in ("branch_gap_m", "leaf_gap_m"):
            lo, hi = getattr(self, name)
            require(0 < lo <= hi, name, "(low, high) with 0 < low <= high", getattr(self, name))


@struct.dataclass
class HarvestParams:
    """Traced parameters: reward weights, OSC gains (1/s^2, 1/s) and action scales."""

    k_t: jax.Array
    k_e: jax.Array
    r_c: jax.Array
    r_s: jax.Array
    kp: jax.Array
    kd: jax.Array
    target_offset_m: jax.Array
    tau_null_scale_nm: jax.Array
    harvest_radius_m: jax.Array


class HarvestEnv(MjxEnv):
    """FR3 fruit harvesting with OSC in the loop; see the module docstring."""

    def __init__(self, config: HarvestConfig):
        super().__init__(config, scene.build_model(config.n_branches, config.n_leaves, config.broad_phase_pairs))
        self.tcp_site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, scene.TCP_SITE)
        self.torque_limit_nm = np.asarray(self.mj_model.actuator_ctrlrange[:, 1])
        self.home_qpos = np.asarray(HOME_QPOS)
        self.geom_kinds = scene.geom_kinds(self.mj_model)
        self.collision_mask = np.array([config.leaves_collide or kind != "leaf" for kind in scene.COLLISION_KINDS],
                                       np.float32)  # [len(COLLISION_KINDS)] 1 where a contact is a collision
        self.obstacle_bodies = np.array([mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
                                         for name in scene.mocap_names(config.n_branches, config.n_leaves)[1:]])

    def default_params(self) -> HarvestParams:
        return traced_defaults(HarvestParams, self.config)

    @property
    def observation_blocks(self) -> ObservationBlocks:
        """The paper's 23 numbers, then each part a config adds, in ``_observe``'s order."""
        c = self.config
        optional = (("fruit", 3, c.observe_fruit), ("time", 1, c.observe_time),
                    ("contact_torque", NUM_JOINTS, c.observe_contact_torque), ("stem", 3, c.observe_stem),
                    ("obstacles", OBSTACLE_FEATURES * len(self.obstacle_bodies), c.observe_obstacles))
        return (("paper", 3 * NUM_JOINTS + 2),) + tuple((name, size) for name, size, on in optional if on)

    @property
    def observation_size(self) -> int:
        return sum(size for _, size in self.observation_blocks)

    @property
    def observation_sets(self) -> ObservationSets:
        """With ``observe_obstacles``: the branches and leaves, the observation's last numbers."""
        if not self.config.observe_obstacles:
            return ()
        count = len(self.obstacle_bodies)
        return ((self.observation_size - OBSTACLE_FEATURES * count, count, OBSTACLE_FEATURES),)

    @property
    def action_size(self) -> int:
        return 3 + NUM_JOINTS if self.config.null_space else 3

    def reset(self, key: jax.Array, params: HarvestParams | None = None) -> State:
        params = self.default_params() if params is None else params
        c = self.config
        key, k_layout, k_q = jax.random.split(key, 3)
        noise = jax.random.uniform(k_q, (NUM_JOINTS,), minval=-c.init_noise_rad, maxval=c.init_noise_rad)
        blank = mjx.make_data(self.model).replace(qpos=jnp.asarray(self.home_qpos, jnp.float32) + noise)
        layout, data = self._clear_layout(k_layout, blank)
        zero = jnp.zeros(())
        info = {"key": key, "fruit_pos": layout.fruit_pos, "steps": jnp.zeros((), jnp.int32),
                "truncated": zero, "collided": zero}
        metrics = {"time_s": zero, "energy_j": zero, "collision": zero, "success": zero,
                   "nan_action": zero, **self._collision_kinds(jnp.zeros(len(scene.COLLISION_KINDS)))}
        return State(data=data, obs=self._observe(data, layout.fruit_pos, info["steps"]), reward=zero,
                     done=zero, metrics=metrics, info=info, params=params)

    def _sample_layout(self, key: jax.Array) -> scene.Layout:
        c = self.config
        return scene.sample_layout(
            key, jnp.asarray(c.fruit_low_m), jnp.asarray(c.fruit_high_m),
            c.n_branches, c.n_leaves, c.branch_gap_m, c.leaf_gap_m,
            None if c.canopy_seed < 0 else jax.random.PRNGKey(c.canopy_seed),
        )

    def _place(self, key: jax.Array, blank: mjx.Data):
        layout = self._sample_layout(key)
        data = blank.replace(mocap_pos=layout.mocap_pos, mocap_quat=layout.mocap_quat)
        return layout, self.mjx_forward(data)

    def _clear_layout(self, key: jax.Array, blank: mjx.Data):
        """A layout whose obstacles keep ``START_CLEARANCE_M`` from the robot at its start.

        Draws up to ``MAX_LAYOUT_TRIES`` layouts and keeps the first clear one (the last
        one if none is, which then shows as an early collision). The first draw is the
        loop's first pass, from a zero placeholder, so that a program holds one copy of
        ``mjx.forward`` (its collision detection is most of what a reset costs to compile).
        The placeholder's data is ``blank`` itself (``mjx.forward`` keeps every field's
        shape), so that a trace of the reset runs ``mjx.forward``'s Python once, not twice.
        """

        def clear(data):
            return jnp.min(data._impl.contact.dist) > START_CLEARANCE_M

        def cond(carry):
            tries, _, _, data = carry
            return (tries == 0) | ((tries < MAX_LAYOUT_TRIES) & ~clear(data))

        def body(carry):
            tries, key, _, _ = carry
            key, sub = jax.random.split(key)
            return (tries + 1, key, *self._place(sub, blank))

        layout_like = jax.eval_shape(self._sample_layout, key)
        placeholder = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), layout_like)
        _, _, layout, data = jax.lax.while_loop(cond, body, (jnp.zeros((), jnp.int32), key, placeholder, blank))
        return layout, data

    def _observe(self, data: mjx.Data, fruit_pos: jax.Array, steps: jax.Array) -> jax.Array:
        """[observation_size] the observation of ``data`` after ``steps`` agent steps, its parts
        in ``observation_blocks``'s order."""
        q, qd = data.qpos[:NUM_JOINTS], data.qvel[:NUM_JOINTS]
        tcp = data.site_xpos[self.tcp_site]
        to_fruit = fruit_pos - tcp
        pointing = data.site_xmat[self.tcp_site].reshape(3, 3)[:, 2]
        angle = jnp.arctan2(jnp.linalg.norm(jnp.cross(pointing, to_fruit)), pointing @ to_fruit)
        parts = {"paper": lambda: jnp.concatenate([jnp.sin(q), jnp.cos(q), qd, jnp.linalg.norm(to_fruit)[None],
                                                   angle[None]]),
                 "fruit": lambda: to_fruit,
                 "time": lambda: (steps / self._episode_steps)[None],
                 "contact_torque": lambda: self.contact_torque(data),
                 "stem": lambda: data.xmat[self.obstacle_bodies[0]].reshape(3, 3)[:, 2],
                 "obstacles": lambda: self._obstacles_seen(data, fruit_pos)}
        return jnp.concatenate([parts[name]() for name, _ in self.observation_blocks])

    @staticmethod
    def contact_torque(data: mjx.Data) -> jax.Array:
        """[NUM_JOINTS] joint torques [N m] of the contact forces of ``data``'s last constraint
        solve: the constraint rows after the equality, friction and limit rows, which MJX
        orders first."""
        impl = data._impl
        first = impl.ne + impl.nf + impl.nl
        return impl.efc_J[first:, :NUM_JOINTS].T @ impl.efc_force[first:]

    def _obstacles_seen(self, data: mjx.Data, fruit_pos: jax.Array) -> jax.Array:
        """[OBSTACLE_FEATURES * obstacles]: per branch and leaf its centre relative to the
        fruit [m], then its body's x and z axes (world frame)."""
        ids = self.obstacle_bodies
        rot = data.xmat[ids].reshape(len(ids), 3, 3)
        return jnp.concatenate([data.xpos[ids] - fruit_pos, rot[:, :, 0], rot[:, :, 2]], axis=1).ravel()

    def touched_kinds(self, data: mjx.Data) -> jax.Array:
        """[len(COLLISION_KINDS)] 1 for each kind of penetrating contact in ``data``, counted
        or not as a collision (a leaf with ``leaves_collide=False``)."""
        contact = data._impl.contact
        pair_kind = jnp.max(jnp.asarray(self.geom_kinds)[contact.geom], axis=-1)
        kinds = jnp.arange(len(scene.COLLISION_KINDS))
        return jnp.any((contact.dist < 0)[:, None] & (pair_kind[:, None] == kinds), axis=0).astype(jnp.float32)

    @staticmethod
    def _collision_kinds(kinds: jax.Array) -> dict[str, jax.Array]:
        return {f"collision_{name}": kinds[i] for i, name in enumerate(scene.COLLISION_KINDS)}

    def guide_action(self, state: State) -> jax.Array:
        """[act] the OSC baseline: 0, the target on the fruit and no null-space torque."""
        return jnp.zeros(self.action_size)

    def osc_targets(self, action: jax.Array, fruit_pos: jax.Array, params: HarvestParams):
        """OSC target x_des [3] (m) and null-space torques [nv] (N m) from ``action``."""
        x_des = fruit_pos + action[:3] * params.target_offset_m
        if self.config.null_space:
            tau_null = action[3:] * params.tau_null_scale_nm
        else:
            tau_null = jnp.zeros(NUM_JOINTS)
        return x_des, tau_null

    def _physics_step(self, data, x_des, tau_null, params):
        """One 1 ms step: OSC torques, clipped to the FR3's limits, then ``mjx.step``."""
        tau = control.osc_torque(self.model, data, self.tcp_site, x_des, tau_null, params.kp, params.kd,
                                 coriolis=self.config.coriolis)
        tau = jnp.clip(tau, -self.torque_limit_nm, self.torque_limit_nm)
        data = self.mjx_step(data.replace(ctrl=tau))
        return data, tau

    def step(self, state: State, action: jax.Array) -> State:
        nan_action = jnp.any(jnp.isnan(action))
        action = jnp.clip(jnp.where(nan_action, 0.0, action), -1.0, 1.0)
        params, fruit = state.params, state.info["fruit_pos"]
        x_des, tau_null = self.osc_targets(action, fruit, params)
        dt = self.physics_dt_s

        collided_before = state.info["collided"]
        end_on_collision = float(self.config.end_on_collision)

        def substep(carry, _):
            data, time_s, energy_j, success, collision, kinds = carry
            live = (success + end_on_collision * collision) == 0
            data, tau = self._physics_step(data, x_des, tau_null, params)
            reached = jnp.linalg.norm(data.site_xpos[self.tcp_site] - fruit) < params.harvest_radius_m
            touched = self.touched_kinds(data) * self.collision_mask
            crash = live * (1 - reached) * (1 - jnp.maximum(collided_before, collision))  # the first contact
            return (
                data,
                time_s + live * dt,
                energy_j + live * dt * jnp.sum(jnp.abs(tau * data.qvel[:NUM_JOINTS])),
                jnp.maximum(success, live * reached),
                jnp.maximum(collision, crash * jnp.max(touched)),
                jnp.maximum(kinds, crash * touched),
            ), None

        zero = jnp.zeros(())
        carry = (state.data, zero, zero, zero, zero, jnp.zeros(len(scene.COLLISION_KINDS)))
        (data, time_s, energy_j, success, collision, kinds), _ = jax.lax.scan(substep, carry, None, self.substeps)
        steps = state.info["steps"] + 1
        ended = jnp.maximum(success, end_on_collision * collision)
        truncated = ((steps >= self._episode_steps) & (ended == 0)).astype(jnp.float32)
        reward = (-params.k_t * time_s - params.k_e * energy_j - params.r_c * collision + params.r_s * success)
        metrics = {"time_s": time_s, "energy_j": energy_j, "collision": collision, "success": success,
                   "nan_action": nan_action.astype(jnp.float32), **self._collision_kinds(kinds)}
        info = {**state.info, "steps": steps, "truncated": truncated,
                "collided": jnp.maximum(collided_before, collision)}
        done = jnp.maximum(ended, truncated)
        return state.replace(data=data, obs=self._observe(data, fruit, steps), reward=reward, done=done,
                             metrics=metrics, info=info)


registry.register("harvest", HarvestEnv, HarvestConfig)
