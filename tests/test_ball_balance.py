"""The ball_balance task: observation, physics step, ball physics, the brick, termination.

References: C MuJoCo (float64) on the same model, numerical derivatives, and hand-worked
numbers in the comments. Two episodes side by side (``ball_balance_fns``), so that one
compiled reset and step serve every test.
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import mjx_harvest
from mjx_harvest.config import ConfigError
from mjx_harvest.registry import make_config
from mjx_harvest.envs import ball_balance_baselines as baselines
from mjx_harvest.envs import ball_balance_scene as scene
from mjx_harvest.envs import ball_balance_table
from mjx_harvest.envs.ball_balance_sweep import sweep
from mjx_harvest.evaluate import make_evaluate
from mjx_harvest.wrappers import Batched

GAINS = baselines.PDGains()
G = 9.81


def _params(env, **changes):
    return env.default_params().replace(**{k: jnp.asarray(v, jnp.float32) for k, v in changes.items()})


def _hold_policy(target_rad):
    """A batched policy holding joints 6, 7 at ``target_rad`` [B, 2] with the PD gains."""

    def policy(state):
        obs = state.obs
        q = jnp.arctan2(obs[:, 0:2], obs[:, 2:4])
        tau = jnp.asarray(GAINS.kp) * (target_rad - q) - jnp.asarray(GAINS.kd) * obs[:, 4:6]
        return jnp.clip(tau / state.params.wrist_torque_nm, -1.0, 1.0)

    return policy


def _run(step, state, policy, n):
    for _ in range(n):
        state = step(state, policy(state))
    return state


def _c_data(env, data, i):
    """C MuJoCo data (float64) with episode ``i``'s qpos, qvel, ctrl and time, forwarded."""
    d = mujoco.MjData(env.mj_model)
    d.qpos[:], d.qvel[:] = np.asarray(data.qpos[i]), np.asarray(data.qvel[i])
    d.ctrl[:], d.time = np.asarray(data.ctrl[i]), float(data.time[i])
    mujoco.mj_forward(env.mj_model, d)
    return d


def _ball_and_quat(env, qpos):
    """Ball centre [3] in the plate frame and the plate's quaternion [4] at ``qpos`` (C)."""
    m = env.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    rot = d.xmat[env.plate_body].reshape(3, 3)
    return rot.T @ (d.xpos[env.ball_body] - d.xpos[env.plate_body]), d.xquat[env.plate_body].copy()


def _gravity_torque(m, d):
    """[nv] g(q) = -sum_b J_com,b^T m_b gravity, from C MuJoCo's body Jacobians."""
    g = np.zeros(m.nv)
    jacp = np.zeros((3, m.nv))
    for b in range(1, m.nbody):
        mujoco.mj_jacBodyCom(m, d, jacp, None, b)
        g -= m.body_mass[b] * jacp.T @ m.opt.gravity
    return g


def test_sizes_and_config_checks(ball_balance_env):
    env = ball_balance_env
    assert env.observation_size == 22 and env.action_size == 2
    assert env.substeps == 5 and env.episode_length == 1000  # 10 ms over 2 ms; 10 s
    assert make_config("ball_balance", action_mode="osc").action_mode == "osc"
    with pytest.raises(ConfigError, match="action_mode"):
        make_config("ball_balance", action_mode="joint")
    with pytest.raises(ConfigError, match="ball_start_m"):
        make_config("ball_balance", ball_start_m=0.2)


def test_scene_plate_level_at_hold_and_brick_above_its_underside(ball_balance_env):
    env = ball_balance_env
    np.testing.assert_allclose(env.plate_home_mat[:, 2], [0, 0, 1], atol=1e-9)  # normal up
    np.testing.assert_allclose(env.plate_home_mat[:, 0] @ [1, 0, 0], 1, atol=1e-9)  # x outward
    # Underside 0.2815 - 0.0025 m (hand-worked from the FK at HOLD_QPOS), brick top 1 cm above.
    m = env.mj_model
    top = m.body_pos[m.body(scene.BRICK_BODY).id][2] + scene.BRICK_HALF_SIZE_M[2]
    assert top == pytest.approx(0.279 + 0.01, abs=1e-3)
    assert scene.brick_overlap_m(m) == pytest.approx(0.01, abs=1e-9)
    assert scene.brick_overlap_m(scene.build_model(0.6, 0.04, 0.021)) == pytest.approx(0.021, abs=1e-9)
    assert m.body_mass[m.body(scene.BRICK_BODY).id] == pytest.approx(1.92)  # 0.08 * 0.08 * 0.3 * 1000
    assert m.body_mass[env.plate_body] == pytest.approx(0.2)


def test_observation_matches_c_mujoco(ball_balance_env, ball_balance_fns):
    """Positions from C MuJoCo's FK; rates by central differences of them along qvel."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    state = _run(step, reset(jax.random.PRNGKey(0), env.default_params()), baselines.pd_policy(), 20)
    m, obs = env.mj_model, np.asarray(state.obs[0])
    d = _c_data(env, state.data, 0)
    q, qd = d.qpos[5:7], d.qvel[5:7]
    np.testing.assert_allclose(obs[:6], np.concatenate([np.sin(q), np.cos(q), qd]), atol=1e-5)
    h = 1e-5
    ahead, behind = d.qpos.copy(), d.qpos.copy()
    mujoco.mj_integratePos(m, ahead, d.qvel, h)
    mujoco.mj_integratePos(m, behind, d.qvel, -h)
    (ball, quat), (ball_a, quat_a), (ball_b, quat_b) = (_ball_and_quat(env, x) for x in (d.qpos, ahead, behind))
    np.testing.assert_allclose(obs[6:8], ball[:2], atol=1e-5)
    np.testing.assert_allclose(obs[8:10], (ball_a - ball_b)[:2] / (2 * h), atol=1e-3)
    np.testing.assert_allclose(obs[10:14], quat, atol=1e-5)
    np.testing.assert_allclose(obs[14:18], (quat_a - quat_b) / (2 * h), atol=1e-3)
    np.testing.assert_allclose(obs[18:20], d.ctrl[5:7], atol=1e-5)
    np.testing.assert_allclose(obs[20:], [0.0027, 0.02], rtol=1e-6)
    assert abs(obs[8]) + abs(obs[9]) > 1e-3  # the ball moves, so the rates were checked


def test_agent_step_matches_c_mujoco(ball_balance_env, ball_balance_fns):
    """Five C MuJoCo steps with the motor law written out in numpy (g(q) from body
    Jacobians, PD on joints 1-5 with the raised-cosine sweep, a * scale on 6 and 7)."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    c = env.config
    state = _run(step, reset(jax.random.PRNGKey(1), env.default_params()), baselines.pd_policy(), 30)
    action = np.array([[0.4, -0.3], [0.0, 0.0]], np.float32)
    after = step(state, jnp.asarray(action))
    m, d = env.mj_model, _c_data(env, state.data, 0)
    kp, kd = np.array(c.hold_kp[:5]), np.array(c.hold_kd[:5])
    for _ in range(5):
        w = 2 * np.pi / c.sweep_period_s
        q_ref = np.array(scene.HOLD_QPOS[:5]) + [c.sweep_amplitude_rad / 2 * (1 - np.cos(w * d.time)), 0, 0, 0, 0]
        qd_ref = np.array([c.sweep_amplitude_rad / 2 * w * np.sin(w * d.time), 0, 0, 0, 0])
        tau = _gravity_torque(m, d)[:7]
        tau[:5] += kp * (q_ref - d.qpos[:5]) + kd * (qd_ref - d.qvel[:5])
        tau[5:] += action[0] * np.array(c.wrist_torque_nm)
        d.ctrl[:] = np.clip(tau, -env.torque_limit_nm, env.torque_limit_nm)
        mujoco.mj_step(m, d)
    np.testing.assert_allclose(np.asarray(after.data.qpos[0]), d.qpos, atol=2e-5)
    np.testing.assert_allclose(np.asarray(after.data.qvel[0, :7]), d.qvel[:7], atol=2e-3)
    np.testing.assert_allclose(np.asarray(after.data.ctrl[0]), d.ctrl, rtol=1e-3, atol=1e-3)


def test_reward_is_weighted_sum_of_logged_terms(ball_balance_env, ball_balance_fns):
    env, (reset, step) = ball_balance_env, ball_balance_fns
    state = _run(step, reset(jax.random.PRNGKey(2), env.default_params()), baselines.pd_policy(), 5)
    m, p = state.metrics, state.params
    dist = np.linalg.norm(np.asarray(state.obs[:, 6:8]), axis=1)
    np.testing.assert_allclose(m["ball_dist_m"], dist, rtol=1e-5)
    np.testing.assert_allclose(m["ball_reward"], np.exp(-1000.0 * dist**2), rtol=1e-4)  # k_ball 1000 /m^2
    expected = p.w_ball * m["ball_reward"] - p.w_tilt * m["tilt_rad2"] - p.w_effort * m["effort"] \
        - p.r_collision * m["collision"] - p.r_ball_off * m["ball_off"]
    np.testing.assert_allclose(state.reward, expected, rtol=1e-6)
    # A centred ball scores 1, one at the plate's edge nothing (exp(-1000 * 0.125^2) = 1.6e-7).
    assert np.exp(-1000.0 * 0.01**2) == pytest.approx(0.905, abs=1e-3)


def test_ball_stays_put_on_a_level_still_plate(ball_balance_env, ball_balance_fns):
    """No sweep, wrist held level: after 1 s the ball has moved less than 1 mm and rests
    on the plate's top (centre 0.0225 m above the plate's mid-plane, up to 0.5 mm in)."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    state = reset(jax.random.PRNGKey(3), _params(env, sweep_amplitude_rad=0.0))
    start = np.asarray(state.obs[:, 6:8])
    level = jnp.tile(jnp.asarray(scene.HOLD_QPOS[5:]), (2, 1))
    after = _run(step, state, _hold_policy(level), 100)
    assert not np.any(np.asarray(after.done))
    np.testing.assert_allclose(np.asarray(after.obs[:, 6:8]), start, atol=1e-3)
    for i in range(2):
        ball, _ = _ball_and_quat(env, np.asarray(after.data.qpos[i]))
        assert 0.022 < ball[2] < 0.0226
    assert float(jnp.max(after.metrics["tilt_rad2"])) < 1e-6


def test_tilted_plate_rolls_the_ball_downhill(ball_balance_env, ball_balance_fns):
    """Episode 0 pitched (+0.05 rad on joint 6), episode 1 rolled (+0.05 rad on joint 7).
    Once the tilt has settled, a rolling thin shell accelerates downhill at
    g sin(theta) / (1 + 2/3) = 0.6 g sin(theta) = 0.294 m/s^2."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    state = reset(jax.random.PRNGKey(4), _params(env, sweep_amplitude_rad=0.0))
    state = state.replace(data=state.data.replace(qpos=state.data.qpos.at[:, 7:9].add(-state.obs[:, 6:8])))
    target = jnp.asarray(scene.HOLD_QPOS[5:]) + 0.05 * jnp.eye(2)
    state = _run(step, state, _hold_policy(target), 20)  # 0.2 s: the wrist settles
    start, start_rate = np.asarray(state.obs[:, 6:8]), np.asarray(state.obs[:, 8:10])
    after = _run(step, state, _hold_policy(target), 30)
    moved = np.asarray(after.obs[:, 6:8]) - start - start_rate * 0.3
    for i in range(2):
        rot = np.asarray(after.data.xmat[i, env.plate_body])
        downhill = -(rot.T @ [0, 0, 1])[:2]  # the plate-frame direction gravity pulls along
        tilt = np.arcsin(np.linalg.norm(downhill))
        assert tilt == pytest.approx(0.05, abs=0.005)
        expected = 0.5 * 0.6 * G * np.sin(tilt) * 0.3**2 * downhill / np.linalg.norm(downhill)
        np.testing.assert_allclose(moved[i], expected, atol=0.1 * np.linalg.norm(expected))
    assert moved[0, 0] > 0.01 and moved[1, 1] > 0.01  # +q6 lowers the far edge (+x), +q7 the +y edge


def _first_nominal_brick_touch_s(env, q6_offset_rad: float) -> float | None:
    """First time (s, 10 ms grid) the brick touches the arm or plate along the nominal sweep
    with joint 6 offset by ``q6_offset_rad`` (C MuJoCo kinematics and collision)."""
    m, c = env.mj_model, env.config
    d = mujoco.MjData(m)
    for t in np.arange(0.0, c.episode_s, 0.01):
        d.qpos[:7] = scene.HOLD_QPOS
        d.qpos[0] = c.sweep_amplitude_rad / 2 * (1 - np.cos(2 * np.pi * t / c.sweep_period_s))
        d.qpos[5] += q6_offset_rad
        mujoco.mj_fwdPosition(m, d)
        for con in d.contact[:d.ncon]:
            if env.brick_geom in (con.geom1, con.geom2) and con.dist < 0:
                return float(t)
    return None


def test_the_brick_is_in_the_way_of_a_level_plate(ball_balance_env, ball_balance_fns):
    """The PD baseline keeps the plate near level, so the sweep carries it into the brick
    when the nominal sweep does (C MuJoCo: about 1.9 s); with the brick's top 1 cm above the
    plate's underside and the brick's inner face about 0.35 m from joint 6's axis, pitching
    the far edge up by 0.04 rad (1.4 cm there) clears it all the way, by 0.02 rad (0.7 cm)
    does not; with the brick taken away the baseline keeps
    the ball past that time."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    touch_s = _first_nominal_brick_touch_s(env, 0.0)
    assert touch_s is not None and 1.5 < touch_s < 2.5
    assert _first_nominal_brick_touch_s(env, -0.04) is None
    assert _first_nominal_brick_touch_s(env, -0.02) is not None
    state = reset(jax.random.PRNGKey(5), env.default_params())
    state = state.replace(data=state.data.replace(qpos=state.data.qpos.at[:, 7:9].add(-0.5 * state.obs[:, 6:8])))
    policy = baselines.pd_policy()
    away = state.replace(data=state.data.replace(mocap_pos=state.data.mocap_pos.at[:, :, 2].set(-5.0)))
    for i in range(int(touch_s / 0.01) + 20):
        state, away = step(state, policy(state)), step(away, policy(away))
        if np.all(np.asarray(state.done)):
            break
    np.testing.assert_array_equal(state.metrics["collision"], [1.0, 1.0])
    assert abs((i + 1) * 0.01 - touch_s) <= 0.05  # the step count is the episode time
    np.testing.assert_array_equal(state.reward < -19, [True, True])  # r_collision 20
    assert not np.any(np.asarray(away.done))


def test_episode_ends_when_the_ball_leaves_the_plate(ball_balance_env, ball_balance_fns):
    """Balls 0.12 m and 0.10 m out along the plate's x, rolling outward at 1 m/s: in 10 ms
    they reach 0.13 m (off: the edge is at 0.125 m) and 0.11 m (still on)."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    state = reset(jax.random.PRNGKey(6), env.default_params())
    ball = jnp.stack([env.ball_start_qpos(jnp.array([0.12, 0.0])), env.ball_start_qpos(jnp.array([0.10, 0.0]))])
    qpos = state.data.qpos.at[:, 7:14].set(ball)
    qvel = state.data.qvel.at[:, 7].set(1.0)  # plate x is the world x at the start
    state = state.replace(data=state.data.replace(qpos=qpos, qvel=qvel))
    after = step(state, jnp.zeros((2, 2)))
    np.testing.assert_allclose(np.asarray(after.obs[:, 6]), [0.13, 0.11], atol=2e-3)
    np.testing.assert_array_equal(after.done, [1.0, 0.0])
    np.testing.assert_array_equal(after.metrics["ball_off"], [1.0, 0.0])
    np.testing.assert_array_equal(after.info["truncated"], [0.0, 0.0])
    np.testing.assert_array_equal(after.metrics["collision"], [0.0, 0.0])


def test_time_limit_marks_a_full_episode(ball_balance_env, ball_balance_fns):
    env, (reset, step) = ball_balance_env, ball_balance_fns
    state = reset(jax.random.PRNGKey(7), _params(env, sweep_amplitude_rad=0.0))
    steps = jnp.array([env.episode_length - 1, 0], jnp.int32)
    after = step(state.replace(info={**state.info, "steps": steps}), jnp.zeros((2, 2)))
    np.testing.assert_array_equal(after.done, [1.0, 0.0])
    np.testing.assert_array_equal(after.info["truncated"], [1.0, 0.0])
    np.testing.assert_array_equal(after.metrics["full_episode"], [1.0, 0.0])


def test_osc_mode_through_make_evaluate():
    """OSC mode with a = 0 (target on the nominal sweep, null space held at the posture),
    0.5 s episodes with the ball starting at the centre and the brick out of reach: the
    plate stays level (the nominal posture's plate is, to 1e-9) and keeps the ball, and
    make_evaluate's per-episode sums give ``summarise``'s row."""
    env = mjx_harvest.make("ball_balance", action_mode="osc", episode_s=0.5, ball_start_m=0.0,
                           brick_azimuth_rad=-1.0)
    assert env.action_size == 10
    totals = jax.jit(make_evaluate(env, lambda state: jnp.zeros((2, 10)), 2))(jax.random.PRNGKey(8))
    row = ball_balance_table.summarise(totals)
    assert row["full_episode_rate"] == 1.0 and row["collision_rate"] == 0.0 and row["ball_off_rate"] == 0.0
    assert row["mean_episode_steps"] == 50
    # The sweep's acceleration (0.24 rad/s^2 at 0.66 m: 0.16 m/s^2) rolls the unbalanced
    # ball at most 0.5 * 0.16 * 0.5^2 = 2 cm in 0.5 s, 1 cm on average.
    assert 0 < row["mean_ball_dist_m"] < 0.02
    assert np.all(np.asarray(totals["tilt_rad2"] / totals["agent_steps"]) < 1e-4)
    assert row["episode_return"] == pytest.approx(float(np.mean(totals["score"])))


def test_pd_clear_reference_is_smooth_and_centred(ball_balance_env):
    """``ball_reference`` against its own numerical derivatives along the whole sweep (the
    rate is d x_ref / dt and the acceleration d rate / dt, way out and back), continuous,
    and with the hand-worked shape of the centred throw: +c = a h^2 / 4 at the pass centre,
    -c at its edges moving at a h, at rest at 0 between the passes, never beyond
    -(c + (a h)^2 / (2 a_s))."""
    params, schedule = ball_balance_env.default_params(), baselines.ClearSchedule()
    dt = 1e-4
    t = jnp.arange(0.0, 10.0, dt)
    x, v, a, passing = (np.asarray(f, np.float64) for f in baselines.ball_reference(t, params, schedule))
    np.testing.assert_allclose(np.gradient(x, dt)[1:-1], v[1:-1], atol=2e-3)
    step = np.abs(np.diff(a)) > 1e-6
    smooth = ~np.concatenate([[True], step]) & ~np.concatenate([step, [True]])  # away from a's steps
    np.testing.assert_allclose(np.gradient(v, dt)[smooth], a[smooth], atol=0.02)
    assert np.max(np.abs(np.diff(x))) < 1e-4 and np.max(np.abs(np.diff(v))) < 1e-3
    t_in, t_out = (float(baselines.sweep_angle_time_s(jnp.asarray(q), params)) for q in schedule.pass_q1_rad)
    h, acc = (t_out - t_in) / 2 + schedule.margin_s, schedule.pass_accel_mps2
    c = acc * h**2 / 4
    i_mid, i_edge = (int(round(tc / dt)) for tc in ((t_in + t_out) / 2, t_in - schedule.margin_s))
    assert x[i_mid] == pytest.approx(c, abs=1e-5) and x[i_edge] == pytest.approx(-c, abs=1e-4)
    assert v[i_edge] == pytest.approx(acc * h, abs=1e-3)
    assert np.mean(passing) == pytest.approx(4 * h / 10.0, abs=1e-3)
    assert np.min(x) == pytest.approx(-(c + (acc * h) ** 2 / (2 * schedule.swing_accel_mps2)), abs=1e-4)
    rest = (t > 4.2) & (t < 5.8)  # between the passes
    assert np.all(x[rest] == 0) and np.all(v[rest] == 0)
    back = 10.0 - t
    xb, vb, _, _ = baselines.ball_reference(back, params, schedule)
    np.testing.assert_allclose(xb, x, atol=1e-6)  # the way back mirrors the way out
    np.testing.assert_allclose(vb, -v, atol=1e-5)


def test_sweep_tilt_cancels_the_plate_acceleration(ball_balance_env):
    """``sweep_tilt_rad`` is minus the nominal plate centre's acceleration over g in the
    plate frame (x outward, y = z cross x), from second differences of
    ``nominal_plate_pos``; the schedule's radius is the scene's (the home point's 2.5 cm
    sideways offset turns the acceleration by 0.04 rad, within the tolerance)."""
    env, schedule = ball_balance_env, baselines.ClearSchedule()
    params = env.default_params()
    home = np.asarray(env.plate_home_pos)
    assert np.hypot(home[0], home[1]) == pytest.approx(schedule.plate_radius_m, abs=1e-3)
    dt = 1e-2  # float32 positions: rounding / dt^2 is 6e-4 m/s^2 here
    for t in (0.5, 1.9, 2.5, 4.0, 5.0, 7.7):
        pos = [np.asarray(env.nominal_plate_pos(jnp.asarray(t + k * dt), params), np.float64) for k in (-1, 0, 1)]
        accel = (pos[0] - 2 * pos[1] + pos[2]) / dt**2
        q1 = float(sweep(jnp.asarray(t), params)[0])
        x_axis, y_axis = np.array([np.cos(q1), -np.sin(q1), 0.0]), np.array([np.sin(q1), np.cos(q1), 0.0])
        expected = -np.array([accel @ x_axis, accel @ y_axis]) / G
        tilt = np.asarray(baselines.sweep_tilt_rad(jnp.asarray([t]), params, schedule))[0]
        np.testing.assert_allclose(tilt, expected, atol=1e-3)


def test_pd_clear_tilt_bound_ramps_from_the_start_and_passes_the_feed_forward(ball_balance_env):
    """``tilt_bound_rad`` by hand: 0.1 rad x t / 0.6 s on the way in (0.05 at 0.3 s, full
    from 0.6 s), a misread start (t within 0.05 s of T = 10 s) ramped as T - t (0.1 x 0.02 /
    0.6 at 9.98 s), and never below the sweep's feed-forward tilt plus 0.002 rad (0.016 rad of
    roll at t = 0 gives a bound of 0.018 there, 0.2 rad of pitch one of 0.202)."""
    params, schedule = ball_balance_env.default_params(), baselines.ClearSchedule()
    t = jnp.array([0.0, 0.3, 0.6, 5.0, 9.98, 9.5])
    sweep_tilt = jnp.array([[0.0, 0.016], [0.0, 0.0], [0.0, 0.0], [0.2, -0.12], [0.0, 0.0], [0.0, 0.0]])
    bound = np.asarray(baselines.tilt_bound_rad(t, sweep_tilt, params, schedule))
    misread = 0.1 * 0.02 / 0.6
    expected = np.array([[0.002, 0.018], [0.05, 0.05], [0.1, 0.1], [0.202, 0.122], [misread, misread], [0.1, 0.1]])
    np.testing.assert_allclose(bound, expected, atol=1e-5)


def test_pd_clear_gets_the_ball_past_the_first_brick_pass(ball_balance_env, ball_balance_fns):
    """``pd_clear`` from two corner starts (+-0.1 m in x and y) through the way-out pass (a
    level plate touches the brick from 1.88 s to 3.13 s): the schedule pitches the far edge up
    by more than the 0.028 rad that clears the brick, so there is no collision (the level
    ``pd`` collides at about 1.9 s), and the throw keeps the ball on the plate to 3.4 s. The
    sweep time it reads from the plate's heading matches the clock to 0.05 s."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    state = reset(jax.random.PRNGKey(9), env.default_params())
    ball = jnp.stack([env.ball_start_qpos(jnp.array([0.1, 0.1])), env.ball_start_qpos(jnp.array([-0.1, -0.1]))])
    state = state.replace(data=state.data.replace(qpos=state.data.qpos.at[:, 7:14].set(ball)))
    policy = jax.jit(baselines.pd_clear_policy())
    sweep_time = jax.jit(baselines.sweep_time_s)
    pitch_in_pass = []
    for i in range(340):
        state = step(state, policy(state))
        assert not np.any(np.asarray(state.done)), f"episode ended at {(i + 1) * 0.01:.2f} s: {state.metrics}"
        t = (i + 1) * 0.01
        if 1.9 <= t <= 3.1:
            q6 = np.arctan2(np.asarray(state.obs[:, 0]), np.asarray(state.obs[:, 2]))
            pitch_in_pass.append(scene.HOLD_QPOS[5] - q6)  # far edge up is positive
        if i % 50 == 49:
            np.testing.assert_allclose(sweep_time(state.obs, state.params), state.data.time, atol=0.05)
    assert np.min(pitch_in_pass) > 0.028
    assert np.all(np.abs(np.asarray(state.obs[:, 6:8])) < scene.PLATE_HALF_SIZE_M[0])


def test_residual_mode_at_zero_is_pd_clear(ball_balance_env, ball_balance_fns):
    """``action_mode="wrist_residual"`` with a = 0 replays the wrist mode driven by
    ``pd_clear``: the same states for 30 agent steps from the same reset, the effort metric
    being pd_clear's action's; a residual adds residual_scale (0.2) times itself, clipped to
    [-1, 1]. The wrist mode's baselines are not offered there (their actions would be added
    to pd_clear's)."""
    env, (reset, step) = ball_balance_env, ball_balance_fns
    residual = mjx_harvest.make("ball_balance", action_mode="wrist_residual")
    r_step = jax.jit(Batched(residual, 2).step)
    state = reset(jax.random.PRNGKey(4), env.default_params())
    mine, reference, policy = state, state, jax.jit(baselines.pd_clear_policy())
    for _ in range(30):
        action = policy(reference)
        reference = step(reference, action)
        mine = r_step(mine, jnp.zeros((2, 2)))
        np.testing.assert_allclose(mine.data.qpos, reference.data.qpos, atol=1e-6)
        # pd_clear's high-gain law, computed in two programs, rounds its float32 actions apart
        np.testing.assert_allclose(mine.metrics["effort"], jnp.sum(action**2, axis=-1), rtol=1e-3, atol=1e-8)
    pushed = r_step(mine, jnp.full((2, 2), 0.5))
    expected = jnp.clip(policy(mine) + 0.2 * 0.5, -1.0, 1.0)
    np.testing.assert_allclose(pushed.metrics["effort"], jnp.sum(expected**2, axis=-1), rtol=1e-5)
    assert residual.action_size == 2 and baselines.baselines(residual) == {}
    assert set(baselines.baselines(env)) == {"pd", "pd_clear"}


def test_the_guide_is_pd_clear_as_the_agents_action(ball_balance_env, ball_balance_fns):
    """SAC's guided envs follow ``pd_clear``: its wrist action in the wrist mode, a = 0 (which
    is ``pd_clear``) in the residual mode; the OSC mode has none and says so."""
    env, (reset, _) = ball_balance_env, ball_balance_fns
    state = reset(jax.random.PRNGKey(6), env.default_params())
    guide = jax.jit(jax.vmap(env.guide_action))(state)
    np.testing.assert_allclose(guide, jax.jit(baselines.pd_clear_policy())(state), rtol=1e-5, atol=1e-6)
    assert float(jnp.abs(guide).max()) > 1e-3
    residual = mjx_harvest.make("ball_balance", action_mode="wrist_residual")
    np.testing.assert_array_equal(jax.vmap(residual.guide_action)(state), 0.0)
    with pytest.raises(NotImplementedError, match="guide_envs=0"):
        mjx_harvest.make("ball_balance", action_mode="osc").guide_action(state)
