"""The harvest task: observation, reward terms, termination, layouts and parameters."""

import copy
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

import mjx_harvest
from conftest import FAST_HARVEST
from mjx_harvest.envs import harvest_baselines, harvest_scene, harvest_table
from mjx_harvest.envs.harvest_baselines import approach_policy
from mjx_harvest.envs.harvest import START_CLEARANCE_M
from mjx_harvest.wrappers import Batched


def test_sizes(harvest_env):
    assert harvest_env.observation_size == 23
    assert harvest_env.action_size == 10
    assert harvest_env.substeps == 20  # 0.02 s agent period over 1 ms physics steps
    assert harvest_env.episode_length == 10
    no_null = mjx_harvest.make("harvest", null_space=False)
    assert no_null.action_size == 3 and no_null.episode_length == 20 and no_null.substeps == 500


def test_observation_matches_state(harvest_env, harvest_fns):
    reset, _ = harvest_fns
    state = reset(jax.random.PRNGKey(0))
    d = state.data
    q, qd, obs = np.asarray(d.qpos[:7]), np.asarray(d.qvel[:7]), np.asarray(state.obs)
    np.testing.assert_allclose(obs[:7], np.sin(q), atol=1e-6)
    np.testing.assert_allclose(obs[7:14], np.cos(q), atol=1e-6)
    np.testing.assert_allclose(obs[14:21], qd, atol=1e-6)
    tcp = np.asarray(d.site_xpos[harvest_env.tcp_site])
    to_fruit = np.asarray(state.info["fruit_pos"]) - tcp
    np.testing.assert_allclose(obs[21], np.linalg.norm(to_fruit), rtol=1e-5)
    pointing = np.asarray(d.site_xmat[harvest_env.tcp_site]).reshape(3, 3)[:, 2]
    cos_angle = pointing @ to_fruit / np.linalg.norm(to_fruit)
    np.testing.assert_allclose(obs[22], np.arccos(cos_angle), atol=1e-4)


def test_the_guide_is_the_osc_baseline(harvest_env, harvest_fns):
    """SAC's guided envs on harvest follow the OSC baseline: action 0 (``harvest_baselines``)."""
    state = harvest_fns[0](jax.random.PRNGKey(0))
    osc = harvest_baselines.baselines(harvest_env)["osc"]
    assert osc.param_overrides == {}
    expected = osc.policy(jax.tree.map(lambda x: x[None], state))[0]
    assert harvest_env.guide_action(state).shape == expected.shape == (harvest_env.action_size,)
    np.testing.assert_array_equal(harvest_env.guide_action(state), expected)


def test_observed_fruit_stem_and_obstacles_match_c_mujoco(harvest_env):
    """With ``observe_fruit``, ``observe_stem`` and ``observe_obstacles`` the observation goes
    on with the tool point's vector to the fruit, the stem's axis (away from the fruit, along
    the line from the fruit's centre to the stem's), then each branch's and leaf's centre
    relative to the fruit and its x and z axes, as C MuJoCo's kinematics place them;
    ``observation_sets`` names the last."""
    c = harvest_env.config
    env = mjx_harvest.make("harvest", observe_fruit=True, observe_stem=True, observe_obstacles=True,
                           control_dt_s=c.control_dt_s, episode_s=c.episode_s)
    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(2), 2))
    n = len(harvest_scene.mocap_names(env.config.n_branches, env.config.n_leaves)) - 1
    assert states.obs.shape == (2, env.observation_size) == (2, 23 + 3 + 3 + 9 * n)
    assert env.observation_blocks == (("paper", 23), ("fruit", 3), ("stem", 3), ("obstacles", 9 * n))
    stems = []
    for obs, qpos, mocap_pos, mocap_quat, fruit in zip(*map(np.asarray, (
            states.obs, states.data.qpos, states.data.mocap_pos, states.data.mocap_quat, states.info["fruit_pos"]))):
        d = mujoco.MjData(env.mj_model)
        d.qpos[:], d.mocap_pos[:], d.mocap_quat[:] = qpos, mocap_pos, mocap_quat
        mujoco.mj_kinematics(env.mj_model, d)
        to_fruit = fruit - d.site_xpos[env.tcp_site]
        assert np.linalg.norm(to_fruit) > 0.1
        np.testing.assert_allclose(obs[23:26], to_fruit, atol=1e-5)
        np.testing.assert_allclose(obs[21], np.linalg.norm(to_fruit), rtol=1e-5)
        stem_body = env.obstacle_bodies[0]
        np.testing.assert_allclose(obs[26:29], d.xmat[stem_body].reshape(3, 3)[:, 2], atol=1e-5)
        rising = d.xpos[stem_body] - fruit
        np.testing.assert_allclose(obs[26:29], rising / np.linalg.norm(rising), atol=1e-5)
        stems.append(obs[26:29])
        seen = obs[29:].reshape(n, 9)
        for row, body in zip(seen, env.obstacle_bodies):
            rot = d.xmat[body].reshape(3, 3)
            np.testing.assert_allclose(row, np.concatenate([d.xpos[body] - fruit, rot[:, 0], rot[:, 2]]), atol=1e-5)
    assert np.arccos(np.clip(stems[0] @ stems[1], -1, 1)) > 0.05  # each layout tilts its stem its own way
    assert env.observation_sets == ((29, n, 9),)
    assert harvest_env.observation_sets == ()


def test_observed_time_is_the_share_of_the_episode_gone(harvest_env, harvest_fns):
    """With ``observe_time`` the paper's 23 numbers go on with agent steps taken over the
    episode's agent steps: 0 at the reset, 3/10 after three of the 10 steps of 0.2 s."""
    c = harvest_env.config
    env = mjx_harvest.make("harvest", observe_time=True, control_dt_s=c.control_dt_s, episode_s=c.episode_s)
    reset, step = harvest_fns
    state = reset(jax.random.PRNGKey(3))
    for _ in range(3):
        state = step(state, jnp.zeros(harvest_env.action_size))
    assert env.episode_length == 10 and env.observation_size == 24
    for steps, expected in ((0, 0.0), (3, 0.3)):
        obs = env._observe(state.data, state.info["fruit_pos"], jnp.int32(steps))
        np.testing.assert_allclose(obs[:23], state.obs, rtol=1e-6)
        np.testing.assert_allclose(obs[23], expected, rtol=1e-6)


CONTACT_ROWS = (mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS, mujoco.mjtConstraint.mjCNSTR_CONTACT_PYRAMIDAL,
                mujoco.mjtConstraint.mjCNSTR_CONTACT_ELLIPTIC)


def test_felt_contact_torque_matches_c_mujoco(harvest_env, harvest_fns):
    """With ``observe_contact_torque`` the paper's 23 numbers go on with the joint torques of
    the contact forces: 0 at a clear start, and with the stem pressed into the palm those of
    C MuJoCo's contact rows (J^T f), not its joint friction. MJX's capsule contacts agree with
    C MuJoCo's (its box contacts, a leaf's, do not, so the stem is the reference)."""
    c = harvest_env.config
    env = mjx_harvest.make("harvest", observe_contact_torque=True, control_dt_s=c.control_dt_s, episode_s=c.episode_s)
    start = harvest_fns[0](jax.random.PRNGKey(4))
    pressed = harvest_env.mjx_forward(_with_obstacle_in_the_palm(harvest_env, start, 1, above_m=0.11).data)
    assert env.observation_size == 30
    fruit = start.info["fruit_pos"]
    for data in (start.data, pressed):
        obs = env._observe(data, fruit, jnp.int32(0))
        np.testing.assert_allclose(obs[:23], harvest_env._observe(data, fruit, jnp.int32(0)), rtol=1e-6)
        np.testing.assert_array_equal(obs[23:], env.contact_torque(data))
    np.testing.assert_array_equal(env.contact_torque(start.data), np.zeros(7))
    m, d = env.mj_model, mujoco.MjData(env.mj_model)
    d.qpos[:], d.qvel[:], d.mocap_pos[:], d.mocap_quat[:] = (np.asarray(x) for x in (
        pressed.qpos, pressed.qvel, pressed.mocap_pos, pressed.mocap_quat))
    mujoco.mj_forward(m, d)
    expected = np.zeros(m.nv)
    mujoco.mj_mulJacTVec(m, d, expected, np.where(np.isin(d.efc_type, CONTACT_ROWS), d.efc_force, 0.0))
    assert np.linalg.norm(expected) > 100 and np.abs(d.qfrc_constraint - expected).max() > 0.5
    np.testing.assert_allclose(env.contact_torque(pressed), expected, atol=0.5)


def test_reward_is_weighted_sum_of_logged_terms(harvest_env, harvest_fns):
    reset, step = harvest_fns
    state = reset(jax.random.PRNGKey(1))
    p = state.params
    for i in range(3):
        state = step(state, jax.random.uniform(jax.random.PRNGKey(i), (10,), minval=-1, maxval=1))
        m = state.metrics
        expected = -p.k_t * m["time_s"] - p.k_e * m["energy_j"] - p.r_c * m["collision"] + p.r_s * m["success"]
        np.testing.assert_allclose(state.reward, expected, rtol=1e-6)


def test_energy_and_time_match_a_python_loop(harvest_env, harvest_fns):
    """The scan's energy (sum |tau qdot| dt, J) equals a plain loop over the 1 ms steps."""
    reset, step = harvest_fns
    state = reset(jax.random.PRNGKey(2))
    action = jnp.full((10,), 0.3)
    after = step(state, action)
    x_des, tau_null = harvest_env.osc_targets(action, state.info["fruit_pos"], state.params)
    physics_step = jax.jit(harvest_env._physics_step)
    data, energy_j = state.data, 0.0
    for _ in range(harvest_env.substeps):
        data, tau = physics_step(data, x_des, tau_null, state.params)
        energy_j += 0.001 * float(np.sum(np.abs(np.asarray(tau) * np.asarray(data.qvel[:7]))))
    assert float(after.metrics["collision"]) == 0 and float(after.metrics["success"]) == 0
    np.testing.assert_allclose(float(after.metrics["energy_j"]), energy_j, rtol=1e-4)
    np.testing.assert_allclose(float(after.metrics["time_s"]), harvest_env.substeps * 0.001, rtol=1e-5)
    np.testing.assert_allclose(after.data.qpos, data.qpos, atol=1e-5)


def _with_fruit_at(state, env, pos):
    mocap = state.data.mocap_pos.at[0].set(pos)
    return state.replace(data=state.data.replace(mocap_pos=mocap), info={**state.info, "fruit_pos": pos})


def test_harvest_ends_the_episode_with_the_success_reward(harvest_env, harvest_fns):
    reset, step = harvest_fns
    state = reset(jax.random.PRNGKey(3))
    state = _with_fruit_at(state, harvest_env, state.data.site_xpos[harvest_env.tcp_site])
    after = step(state, jnp.zeros(10))
    assert float(after.metrics["success"]) == 1 and float(after.done) == 1
    # Harvested in the first 1 ms step: reward = r_s - k_t * 0.001 s - k_e * energy.
    expected = 2.3 - 0.3 * 0.001 - 0.034 * float(after.metrics["energy_j"])
    np.testing.assert_allclose(float(after.reward), expected, rtol=1e-5)
    np.testing.assert_allclose(float(after.metrics["time_s"]), 0.001, rtol=1e-5)


def _with_obstacle_in_the_palm(env, state, mocap_row: int, above_m: float = 0.07):
    """``state`` with the obstacle of ``mocap_row`` moved into the hand's palm, ``above_m``
    above the tool point."""
    hand = state.data.site_xpos[env.tcp_site]
    mocap = state.data.mocap_pos.at[mocap_row].set(hand + jnp.array([0.0, 0.0, above_m]))
    return state.replace(data=state.data.replace(mocap_pos=mocap))


def _c_mujoco_touched_kinds(env, state) -> set[str]:
    """The kinds of C MuJoCo's penetrating contacts in ``state``'s configuration."""
    d = mujoco.MjData(env.mj_model)
    d.qpos[:], d.mocap_pos[:], d.mocap_quat[:] = (np.asarray(x) for x in (
        state.data.qpos, state.data.mocap_pos, state.data.mocap_quat))
    mujoco.mj_forward(env.mj_model, d)
    return {harvest_scene.COLLISION_KINDS[max(env.geom_kinds[c.geom])] for c in d.contact[:d.ncon] if c.dist < 0}


@pytest.mark.parametrize("row, kind", [(1, "stem"), (2, "branch"), (4, "leaf")])
def test_collision_ends_the_episode_with_the_penalty_and_names_what_was_hit(harvest_env, harvest_fns, row, kind):
    reset, step = harvest_fns
    assert harvest_env.config.n_branches == 3  # rows: fruit, stem, 2 branches, leaves
    state = _with_obstacle_in_the_palm(harvest_env, reset(jax.random.PRNGKey(4)), row)
    assert _c_mujoco_touched_kinds(harvest_env, state) == {kind}
    after = step(state, jnp.zeros(10))
    assert float(after.metrics["collision"]) == 1 and float(after.done) == 1
    assert float(after.metrics["success"]) == 0
    assert float(after.reward) < -4.7 + 1e-3
    hit = {k for k in harvest_scene.COLLISION_KINDS if float(after.metrics[f"collision_{k}"]) == 1}
    assert hit == {kind}


def _crowded(env, data, key):
    """``data`` with the joints moved up to 0.5 rad and every branch and leaf put within 12
    cm of the palm in a random orientation: many robot-obstacle pairs inside each other's
    bounding spheres at once, where MJX's broad phase (the config's ``broad_phase_pairs``)
    would first drop a penetrating pair."""
    k_q, k_pos, k_rot = jax.random.split(key, 3)
    nq, n_obstacles = data.qpos.shape[0], data.mocap_pos.shape[0] - 1  # row 0 is the fruit
    qpos = data.qpos + jax.random.uniform(k_q, (nq,), minval=-0.5, maxval=0.5)
    moved = mjx.kinematics(env.model, data.replace(qpos=qpos))
    palm = moved.site_xpos[env.tcp_site] - 0.07 * moved.site_xmat[env.tcp_site].reshape(3, 3)[:, 2]
    pos = palm + jax.random.uniform(k_pos, (n_obstacles, 3), minval=-0.12, maxval=0.12)
    quat = jax.random.normal(k_rot, (n_obstacles, 4))
    quat = quat / jnp.linalg.norm(quat, axis=1, keepdims=True)
    return data.replace(qpos=qpos, mocap_pos=data.mocap_pos.at[1:].set(pos),
                        mocap_quat=data.mocap_quat.at[1:].set(quat))


def _full_detection(mj_model: mujoco.MjModel) -> mjx.Model:
    """``mj_model`` for MJX with every candidate pair collided and every contact kept (the
    scene's ``max_geom_pairs`` and ``max_contact_points`` off)."""
    full = copy.copy(mj_model)
    for name in ("max_geom_pairs", "max_contact_points"):
        full.numeric_data[mujoco.mj_name2id(full, mujoco.mjtObj.mjOBJ_NUMERIC, name)] = -1
    return mjx.put_model(full)


def test_broad_phase_keeps_every_kind_of_penetration(harvest_env, harvest_fns):
    """In crowded states the scene's collision detection (MJX's broad phase keeping 24 pairs
    per collision function, then the 8 deepest contacts) finds the kinds that colliding every
    candidate pair finds, wherever those are at most 8 contacts (beyond that
    ``max_contact_points`` drops some by design). The full detection is MJX's own, which the
    tests above hold to C MuJoCo. With 16 pairs kept instead of 24 this fails."""
    reset, _ = harvest_fns
    data = reset(jax.random.PRNGKey(6)).data
    pairs_id = mujoco.mj_name2id(harvest_env.mj_model, mujoco.mjtObj.mjOBJ_NUMERIC, "max_geom_pairs")
    assert harvest_env.mj_model.numeric_data[pairs_id] == harvest_env.config.broad_phase_pairs == 24
    full_model = _full_detection(harvest_env.mj_model)
    full_data = mjx.make_data(full_model)

    def both(key):
        crowded = _crowded(harvest_env, data, key)
        full = mjx.forward(full_model, full_data.replace(
            qpos=crowded.qpos, mocap_pos=crowded.mocap_pos, mocap_quat=crowded.mocap_quat))
        scene = mjx.forward(harvest_env.model, crowded)
        return (harvest_env.touched_kinds(scene), harvest_env.touched_kinds(full),
                jnp.sum(full._impl.contact.dist < 0))

    found, expected, penetrating = jax.device_get(
        jax.jit(jax.vmap(both))(jax.random.split(jax.random.PRNGKey(8), 128)))
    kept = penetrating <= 8
    np.testing.assert_array_equal(found[kept], expected[kept])
    assert (expected[kept].sum(axis=1) >= 2).sum() >= 20  # crowded: two or more kinds at once
    assert kept.sum() >= 96


def test_without_end_on_collision_the_first_contact_is_penalised_once_and_a_harvest_can_follow(harvest_env):
    c = harvest_env.config
    env = mjx_harvest.make("harvest", end_on_collision=False, control_dt_s=c.control_dt_s, episode_s=c.episode_s)
    reset, step = jax.jit(env.reset), jax.jit(env.step)
    state = _with_obstacle_in_the_palm(env, reset(jax.random.PRNGKey(4)), 4)  # a leaf
    hit = step(state, jnp.zeros(10))
    assert float(hit.metrics["collision"]) == 1 and float(hit.metrics["collision_leaf"]) == 1
    assert float(hit.done) == 0 and float(hit.reward) < -4.7 + 1e-3
    still_touching = step(hit, jnp.zeros(10))
    assert float(still_touching.metrics["collision"]) == 0 and float(still_touching.metrics["collision_leaf"]) == 0
    assert float(still_touching.done) == 0 and float(still_touching.reward) > -1.0
    fruit_at_hand = still_touching.replace(info={**still_touching.info,
                                                 "fruit_pos": still_touching.data.site_xpos[env.tcp_site]})
    harvested = step(fruit_at_hand, jnp.zeros(10))
    assert float(harvested.metrics["success"]) == 1 and float(harvested.done) == 1
    assert float(harvested.metrics["collision"]) == 0


def test_a_leaf_that_does_not_collide_still_blocks_the_arm_and_the_stem_still_collides(harvest_env):
    c = harvest_env.config
    env = mjx_harvest.make("harvest", leaves_collide=False, control_dt_s=c.control_dt_s, episode_s=c.episode_s)
    reset, step = jax.jit(env.reset), jax.jit(env.step)
    start = reset(jax.random.PRNGKey(4))
    in_leaf = _with_obstacle_in_the_palm(env, start, 4)
    assert _c_mujoco_touched_kinds(env, in_leaf) == {"leaf"}
    after, free = step(in_leaf, jnp.zeros(10)), step(start, jnp.zeros(10))
    assert float(after.metrics["collision"]) == 0 and float(after.metrics["collision_leaf"]) == 0
    assert float(after.done) == 0 and float(after.reward) > -1.0
    pushed = after.data.site_xpos[env.tcp_site] - free.data.site_xpos[env.tcp_site]
    assert float(jnp.linalg.norm(pushed)) > 1e-3  # the leaf's contact moved the hand
    in_stem = step(_with_obstacle_in_the_palm(env, start, 1), jnp.zeros(10))
    assert float(in_stem.metrics["collision_stem"]) == 1 and float(in_stem.done) == 1


def test_layouts_leave_the_start_pose_clear(harvest_env):
    states = jax.jit(Batched(harvest_env, 16).reset)(jax.random.PRNGKey(5))
    min_dist = np.asarray(states.data._impl.contact.dist).min(axis=1)
    assert (min_dist > START_CLEARANCE_M).all()
    fruit = np.asarray(states.info["fruit_pos"])
    lo, hi = np.array(harvest_env.config.fruit_low_m), np.array(harvest_env.config.fruit_high_m)
    assert ((fruit >= lo) & (fruit <= hi)).all()
    assert np.unique(fruit[:, 0]).size == 16  # a new layout per episode


def test_a_canopy_seed_puts_the_same_canopy_around_every_fruit(harvest_env):
    """With ``canopy_seed`` the stem and leaves keep their offsets from the fruit and the
    leaves their orientations, however the fruit moves; without it they change."""
    env = mjx_harvest.make("harvest", **FAST_HARVEST, canopy_seed=3)
    kept = [1, *range(1 + env.config.n_branches, 1 + env.config.n_branches + env.config.n_leaves)]

    def canopy(env, seed):
        layout = env._sample_layout(jax.random.PRNGKey(seed))
        offsets = np.asarray(layout.mocap_pos - layout.fruit_pos)[kept]
        return np.asarray(layout.fruit_pos), offsets, np.asarray(layout.mocap_quat)[kept]

    (fruit_a, offsets_a, quats_a), (fruit_b, offsets_b, quats_b) = canopy(env, 0), canopy(env, 1)
    assert np.linalg.norm(fruit_a - fruit_b) > 0.05
    np.testing.assert_allclose(offsets_a, offsets_b, atol=1e-6)
    np.testing.assert_allclose(quats_a, quats_b, atol=1e-6)
    (_, offsets_a, _), (_, offsets_b, _) = canopy(harvest_env, 0), canopy(harvest_env, 1)
    assert np.abs(offsets_a - offsets_b).max() > 0.01


def test_nan_action_is_replaced_and_counted(harvest_env, harvest_fns):
    reset, step = harvest_fns
    state = reset(jax.random.PRNGKey(6))
    bad = step(state, jnp.full((10,), jnp.nan))
    zero = step(state, jnp.zeros(10))
    assert float(bad.metrics["nan_action"]) == 1 and float(zero.metrics["nan_action"]) == 0
    np.testing.assert_array_equal(bad.obs, zero.obs)


def test_params_sweep_is_a_vmap(harvest_env):
    """Gains are traced: a batch of envs with different kp runs in one program."""
    base = harvest_env.default_params()
    kps = jnp.array([0.0, 25.0, 200.0])
    params = jax.tree.map(lambda x: jnp.broadcast_to(x, (3, *x.shape)), base).replace(kp=kps, kd=2 * jnp.sqrt(kps))
    env = Batched(harvest_env, 3, batched_params=True)
    state = jax.jit(env.reset)(jax.random.PRNGKey(0), params)
    # The same layout for all three, so only the gains differ.
    state = state.replace(data=jax.tree.map(lambda x: jnp.broadcast_to(x[0], x.shape), state.data),
                          info=jax.tree.map(lambda x: jnp.broadcast_to(x[0], x.shape), state.info))
    after = jax.jit(env.step)(state, jnp.zeros((3, 10)))
    moved = np.linalg.norm(np.asarray(after.data.qpos - state.data.qpos), axis=1)
    assert moved[0] < moved[1] < moved[2]


def test_quat_z_to_turns_z_onto_the_direction():
    for v in ([0.3, -0.2, 0.9], [1.0, 0.0, 0.0], [0.1, 0.5, -0.4]):
        q = np.asarray(harvest_scene.quat_z_to(jnp.array(v)))
        w, x, y, z = q
        # Third column of the rotation matrix of q: the image of the z axis.
        z_image = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        u = np.array(v) / np.linalg.norm(v)
        assert abs(abs(z_image @ u) - 1) < 1e-6


@pytest.mark.parametrize(
    "overrides, message",
    [
        (dict(n_branches=0), "n_branches"),
        (dict(broad_phase_pairs=0), "broad_phase_pairs"),
        (dict(canopy_seed=-2), "canopy_seed"),
        (dict(kp=-1.0), "kp"),
        (dict(null_space=1), "null_space"),
        (dict(fruit_low_m=(0.9, 0.0, 0.0)), "fruit_low_m"),
        (dict(fruit_low_m=(0.4, 0.0)), "3 numbers"),
        (dict(bogus=1), "valid fields"),
    ],
)
def test_bad_config_names_the_field(overrides, message):
    with pytest.raises(ValueError, match=message):
        mjx_harvest.make("harvest", **overrides)


def test_make_shares_one_env_per_config(harvest_env):
    """The conftest's task and config again: the same env, hence its traces; another
    config: another env."""
    assert mjx_harvest.make("harvest", **FAST_HARVEST) is harvest_env
    assert mjx_harvest.make("harvest", **FAST_HARVEST, kp=50) is not harvest_env


def test_unknown_task_lists_the_registered_ones():
    with pytest.raises(ValueError, match="registered tasks: ball_balance, harvest, point_reach"):
        mjx_harvest.make("harvset")


def test_table_row_counts_collisions_by_kind():
    """Four episodes, by hand: two collided, one touching a leaf and a branch at once."""
    totals = {k: np.zeros(4) for k in ("score", "time_s", "energy_j", "success", "nan_action")}
    totals |= {f"collision_{k}": np.zeros(4) for k in harvest_scene.COLLISION_KINDS}
    totals["collision"] = np.array([1.0, 1.0, 0.0, 0.0])
    totals["collision_leaf"] = np.array([1.0, 0.0, 0.0, 0.0])
    totals["collision_branch"] = np.array([1.0, 1.0, 0.0, 0.0])
    row = harvest_table.summarise(totals)
    assert row["collision_rate"] == 0.5
    assert row["collision_rate_by_kind"] == {"self": 0.0, "floor": 0.0, "stem": 0.0, "branch": 0.5, "leaf": 0.25}


def test_approach_policy_aims_beside_the_fruit_then_at_it():
    policy = approach_policy(10, jnp.array([-1.0, 0.5, 0.0]), approach_steps=2)
    actions = np.asarray(policy(SimpleNamespace(info={"steps": jnp.array([0, 1, 2, 7])})))
    expected = np.zeros((4, 10))
    expected[:2, :3] = [-1.0, 0.5, 0.0]
    np.testing.assert_array_equal(actions, expected)
