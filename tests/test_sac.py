"""SAC: losses against hand-worked numbers, the replay ring against a Python list, the
transition bookkeeping at terminations and time limits, learning on point_reach, one trace
per chunk, and config checks."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mjx_harvest
from mjx_harvest.agents.running_stats import init_stats, update_stats
from mjx_harvest.agents.sac import losses, replay
from mjx_harvest.agents.sac.networks import (
    SACNetworks, TanhGaussianActor, make_inference_fn, make_sac_networks, sample_tanh_gaussian,
    tanh_gaussian_log_prob)
from mjx_harvest.agents.sac.train import (
    SACConfig, collect, evaluate_policy, exploration_noise, init, make_chunked, make_setup, make_train, update)
from mjx_harvest.env import Env, State

# ---------------------------------------------------------------------------------------
# Losses with stub networks: ``sample`` returns a fixed log-prob, ``q`` fixed values.


def stub_networks() -> SACNetworks:
    """Actor params {'action', 'log_prob'} returned as they are; critic params {'q'} [B, 2]."""
    return SACNetworks(
        init=None,
        sample=lambda p, obs, key: (p["action"], p["log_prob"]),
        mode=lambda p, obs: p["action"],
        q=lambda p, obs, action: p["q"],
        obs_size=1, action_size=1, sample_with=None)


# Three transitions: a normal step, a termination, and a time-limit truncation (which is
# stored with terminated = 0 and the true final observation as next_obs).
REWARD = jnp.array([1.0, 2.0, -1.0])
TERMINATED = jnp.array([0.0, 1.0, 0.0])
NEXT_Q = jnp.array([[2.0, 3.0], [5.0, 4.0], [1.0, -1.0]])  # target twins at (s', a')
NEXT_LOG_PROB = jnp.array([0.5, 0.2, -1.0])
ALPHA, GAMMA = 0.1, 0.9
# Row 0: min(2, 3) = 2;  2 - 0.1 * 0.5 = 1.95;      y = 1 + 0.9 * 1.95 = 2.755
# Row 1: terminated, no bootstrap:                  y = 2
# Row 2: min(1, -1) = -1; -1 - 0.1 * (-1) = -0.9;   y = -1 + 0.9 * (-0.9) = -1.81
EXPECTED_TARGET = np.array([2.755, 2.0, -1.81])


def test_soft_bellman_target_by_hand():
    y = losses.soft_bellman_target(REWARD, TERMINATED, NEXT_Q, NEXT_LOG_PROB, ALPHA, GAMMA)
    np.testing.assert_allclose(y, EXPECTED_TARGET, rtol=1e-6)


def test_termination_stops_bootstrapping_truncation_does_not():
    # The same row as a termination and as a truncation (terminated = 0): only the latter
    # adds gamma * soft value = 0.9 * 1.95 = 1.755 (row 0's numbers).
    args = (jnp.array([1.0, 1.0]), jnp.array([1.0, 0.0]), jnp.array([[2.0, 3.0]] * 2),
            jnp.array([0.5, 0.5]), ALPHA, GAMMA)
    np.testing.assert_allclose(losses.soft_bellman_target(*args), [1.0, 2.755], rtol=1e-6)


def test_critic_loss_by_hand():
    nets = stub_networks()
    q = jnp.array([[2.5, 3.0], [2.0, 1.0], [-2.0, -1.81]])
    batch = losses.Transition(obs=jnp.zeros((3, 1)), action=jnp.zeros((3, 1)), reward=REWARD,
                              next_obs=jnp.zeros((3, 1)), terminated=TERMINATED, ended=TERMINATED)
    actor = {"action": jnp.zeros((3, 1)), "log_prob": NEXT_LOG_PROB}
    loss_fn = lambda critic: losses.critic_loss(  # noqa: E731
        critic, {"q": NEXT_Q}, actor, nets, batch, jax.random.PRNGKey(0), ALPHA, GAMMA)
    (loss, metrics), grads = jax.value_and_grad(loss_fn, has_aux=True)({"q": q})
    # q - y: row 0 (-0.255, 0.245), row 1 (0, -1), row 2 (-0.19, 0);
    # squares 0.065025 + 0.060025 + 0 + 1 + 0.0361 + 0 = 1.16115;
    # 0.5 * sum over twins of the batch mean = 0.5 * 1.16115 / 3 = 0.193525
    np.testing.assert_allclose(loss, 0.193525, rtol=1e-5)
    np.testing.assert_allclose(metrics["q_mean"], np.mean(q), rtol=1e-6)
    # d loss / d q = (q - y) / B: the target carries no gradient.
    np.testing.assert_allclose(grads["q"], (q - EXPECTED_TARGET[:, None]) / 3, atol=1e-6)
    # Reward scale 2 doubles the rewards in y: row 1 becomes 4, error (-2, -3) there.
    scaled, _ = losses.critic_loss({"q": q}, {"q": NEXT_Q}, actor, nets, batch,
                                   jax.random.PRNGKey(0), ALPHA, GAMMA, reward_scale=2.0)
    assert float(scaled) > float(loss) + 1.0


def test_actor_loss_by_hand():
    nets = stub_networks()
    actor = {"action": jnp.zeros((2, 1)), "log_prob": jnp.array([0.5, -1.0])}
    critic = {"q": jnp.array([[1.0, 2.0], [3.0, 0.0]])}
    data_action = jnp.array([[0.5], [-1.0]])
    loss, metrics = losses.actor_loss(actor, critic, nets, jnp.zeros((2, 1)), jax.random.PRNGKey(0), 0.2,
                                      data_action)
    # alpha log pi - min Q: 0.2 * 0.5 - 1 = -0.9 and 0.2 * (-1) - 0 = -0.2; mean -0.55
    np.testing.assert_allclose(loss, -0.55, rtol=1e-6)
    np.testing.assert_allclose(metrics["entropy"], 0.25, rtol=1e-6)
    # The cloning term: the mode 0 against the buffer's 0.5 and -1: (0.25 + 1) / 2 = 0.625;
    # with weight 2 it adds 1.25.
    loss, metrics = losses.actor_loss(actor, critic, nets, jnp.zeros((2, 1)), jax.random.PRNGKey(0), 0.2,
                                      data_action, bc_weight=2.0)
    np.testing.assert_allclose([loss, metrics["bc_loss"]], [-0.55 + 1.25, 0.625], rtol=1e-6)


def test_alpha_loss_sign():
    grad = jax.grad(lambda la, lp: losses.alpha_loss(la, lp, -2.0)[0])
    log_alpha = jnp.log(0.5)
    # Entropy -log pi = 0.5 above the target -2: log pi + target = [-3, -2], mean -2.5;
    # loss = -0.5 * (-2.5) = 1.25, and d/d log_alpha = 1.25 > 0 (descent lowers alpha).
    loss, metrics = losses.alpha_loss(log_alpha, jnp.array([-1.0, 0.0]), -2.0)
    np.testing.assert_allclose([loss, metrics["alpha"]], [1.25, 0.5], rtol=1e-6)
    assert float(grad(log_alpha, jnp.array([-1.0, 0.0]))) == pytest.approx(1.25)
    # Entropy -3.5 below the target: log pi + target = [1, 2]; gradient -0.75 (alpha grows).
    assert float(grad(log_alpha, jnp.array([3.0, 4.0]))) == pytest.approx(-0.75)


def test_soft_update():
    target, online = {"w": jnp.array([0.0, 10.0])}, {"w": jnp.array([1.0, 0.0])}
    # 0.9 * [0, 10] + 0.1 * [1, 0] = [0.1, 9]
    np.testing.assert_allclose(losses.soft_update(target, online, 0.1)["w"], [0.1, 9.0], rtol=1e-6)


def test_tanh_gaussian_log_prob_against_numpy():
    rng = np.random.default_rng(0)
    u = rng.normal(0.0, 2.0, size=(5, 3))
    mean = rng.normal(size=(5, 3))
    log_std = rng.uniform(-2.0, 1.0, size=(5, 3))
    std = np.exp(log_std)
    gaussian = -0.5 * ((u - mean) / std) ** 2 - np.log(std) - 0.5 * np.log(2 * np.pi)
    expected = gaussian.sum(-1) - np.log(1.0 - np.tanh(u) ** 2).sum(-1)
    got = tanh_gaussian_log_prob(jnp.asarray(u, jnp.float32), jnp.asarray(mean, jnp.float32),
                                 jnp.asarray(log_std, jnp.float32))
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-4)
    # Far in the tail the stable form stays finite where 1 - tanh(u)^2 rounds to 0 in float32.
    tail = tanh_gaussian_log_prob(jnp.array([[12.0]]), jnp.zeros((1, 1)), jnp.zeros((1, 1)))
    np.testing.assert_allclose(tail, -0.5 * 144 - 0.5 * np.log(2 * np.pi) - 2 * (np.log(2) - 12.0),
                               rtol=1e-5)


def test_sample_is_squashed_and_its_log_prob_matches():
    mean, log_std = jnp.array([[0.3, -0.5]] * 4), jnp.array([[-1.0, 0.0]] * 4)
    action, log_prob = sample_tanh_gaussian(mean, log_std, jax.random.PRNGKey(3))
    assert action.shape == (4, 2) and log_prob.shape == (4,)
    assert float(jnp.max(jnp.abs(action))) < 1.0
    np.testing.assert_allclose(log_prob, tanh_gaussian_log_prob(jnp.arctanh(action), mean, log_std),
                               rtol=1e-3, atol=1e-3)


def test_networks_shapes_and_inference_folds_in_normalisation():
    nets = make_sac_networks(4, 2, hidden=(8, 8))
    actor_params, critic_params = nets.init(jax.random.PRNGKey(0))
    obs = jax.random.normal(jax.random.PRNGKey(1), (5, 4)) * 3.0 + 2.0
    assert nets.q(critic_params, obs, jnp.zeros((5, 2))).shape == (5, 2)
    stats = update_stats(init_stats(4), obs)
    policy = make_inference_fn(nets)
    key = jax.random.PRNGKey(2)
    deterministic = policy((stats, actor_params), obs, key, True)
    normalised = (obs - stats.mean) / stats.std
    np.testing.assert_allclose(deterministic, nets.mode(actor_params, normalised), atol=1e-6)
    assert not np.allclose(deterministic, nets.mode(actor_params, obs), atol=1e-4)
    stochastic = policy((stats, actor_params), obs, key, False)
    assert stochastic.shape == (5, 2) and not np.allclose(stochastic, deterministic)


@pytest.mark.parametrize("init_log_std", [-1.5, -3.0, 1.0])
def test_untrained_actor_starts_at_init_log_std(init_log_std):
    # The actor's last layer is scaled by 0.01, so its raw outputs are small and the log std
    # is spread around the requested value.
    nets = make_sac_networks(4, 2, hidden=(8, 8), init_log_std=init_log_std)
    actor = TanhGaussianActor((8, 8), 2, init_log_std=init_log_std)
    actor_params, _ = nets.init(jax.random.PRNGKey(0))
    obs = jax.random.normal(jax.random.PRNGKey(1), (256, 4))
    _, log_std = actor.apply(actor_params, obs)
    assert abs(float(jnp.mean(log_std)) - init_log_std) < 0.1 and float(jnp.std(log_std)) < 0.3


# ---------------------------------------------------------------------------------------
# Replay buffer against a Python list model of the newest ``capacity`` items.


def test_replay_ring_keeps_the_newest_and_samples_filled_slots():
    capacity = 5
    buffer = replay.init_buffer(capacity, {"id": jnp.zeros((), jnp.int32), "x": jnp.zeros(2)})
    add, sample = jax.jit(replay.add), jax.jit(replay.sample, static_argnums=2)
    model: list[int] = []
    next_id = 0
    for step, batch in enumerate([2, 3, 3, 1, 4]):
        ids = np.arange(next_id, next_id + batch)
        next_id += batch
        buffer = add(buffer, {"id": jnp.asarray(ids, jnp.int32),
                              "x": jnp.asarray(np.stack([ids, -ids], 1), jnp.float32)})
        model = (model + list(ids))[-capacity:]
        assert int(buffer.size) == len(model) == min(next_id, capacity)
        stored = np.asarray(buffer.data["id"][: int(buffer.size)])
        assert sorted(stored) == sorted(model)
        # Item k sits in slot k % capacity (the ring's write order).
        for k in model:
            assert int(buffer.data["id"][k % capacity]) == k
            np.testing.assert_array_equal(buffer.data["x"][k % capacity], [k, -k])
        drawn = sample(buffer, jax.random.PRNGKey(step), 400)
        assert set(np.asarray(drawn["id"]).tolist()) == set(model)  # all filled slots, no others
        np.testing.assert_array_equal(drawn["x"][:, 0], drawn["id"])  # leaves stay paired
    assert int(buffer.insert_index) == next_id % capacity


def test_replay_rejects_a_batch_larger_than_capacity():
    buffer = replay.init_buffer(3, {"x": jnp.zeros(())})
    with pytest.raises(ValueError, match="capacity 3"):
        replay.add(buffer, {"x": jnp.zeros(4)})

# ---------------------------------------------------------------------------------------
# Transitions: time limits bootstrap from the true final obs, terminations do not.


class Cliff(Env):
    """obs [1] = steps taken; the episode terminates (not a time limit) after 2 steps."""

    def __init__(self):
        super().__init__(config=None)

    def default_params(self):
        return jnp.zeros(())

    def reset(self, key, params=None):
        zero = jnp.zeros(())
        return State(data=zero, obs=jnp.zeros(1), reward=zero, done=zero, metrics={},
                     info={"key": key, "truncated": zero}, params=self.default_params())

    def step(self, state, action):
        steps = state.data + 1.0
        return state.replace(data=steps, obs=steps[None], reward=steps,
                             done=(steps >= 2).astype(jnp.float32))

    observation_size = 1
    action_size = 1
    episode_length = 10


@pytest.mark.parametrize("task", ["point_reach", "cliff"])
def test_collect_marks_terminations_not_truncations(task):
    # point_reach with 2-step episodes ends by its time limit; Cliff terminates at step 2.
    env = mjx_harvest.make("point_reach", episode_steps=2) if task == "point_reach" else Cliff()
    config = SACConfig().validated(num_envs=3, buffer_size=8, total_env_steps=30, hidden=(8, 8),
                                   learning_starts=100)
    setup = make_setup(config, env)
    ts = init(config, env, jax.random.PRNGKey(0))
    step = jax.jit(lambda s: collect(setup, s))
    ts, _ = step(ts)
    ts, metrics = step(ts)  # the second step ends every episode
    data = ts.buffer.data
    assert int(ts.buffer.size) == 6 and float(metrics["episodes"]) == 3.0
    np.testing.assert_array_equal(data.terminated[:3], 0.0)
    np.testing.assert_array_equal(data.terminated[3:6], 1.0 if task == "cliff" else 0.0)
    np.testing.assert_array_equal(data.ended[:6], [0.0] * 3 + [1.0] * 3)  # every end, truncations too
    # next_obs of the last step is the old episode's final obs, not the fresh reset obs.
    assert not np.allclose(data.next_obs[3:6], ts.env_state.obs)
    if task == "cliff":
        np.testing.assert_array_equal(data.next_obs[3:6, 0], 2.0)
        np.testing.assert_array_equal(ts.env_state.obs[:, 0], 0.0)
    else:  # the point moved by action * max_speed * dt from where it was
        moved = data.obs[3:6, :2] + data.action[3:6] * 1.0 * 0.1
        np.testing.assert_allclose(data.next_obs[3:6, :2], moved, atol=1e-6)
        np.testing.assert_allclose(data.next_obs[:3], data.obs[3:6], atol=1e-6)


@pytest.mark.parametrize("uniform_warmup", [True, False])
def test_warmup_actions_are_uniform_or_the_initial_policys(uniform_warmup):
    env = mjx_harvest.make("point_reach")
    config = SACConfig().validated(num_envs=64, buffer_size=64, total_env_steps=640, hidden=(8, 8),
                                   learning_starts=100, normalize_obs=False, uniform_warmup=uniform_warmup)
    setup = make_setup(config, env)
    ts = init(config, env, jax.random.PRNGKey(0))
    _, act_key, _ = jax.random.split(ts.key, 3)
    policy_action, _ = setup.networks.sample(ts.actor_params, ts.env_state.obs, act_key)
    ts, _ = jax.jit(lambda s: collect(setup, s))(ts)
    action = np.asarray(ts.buffer.data.action[:64])
    if uniform_warmup:  # U(-1, 1): a standard deviation of 1/sqrt(3), not the policy's 0.22
        assert not np.allclose(action, policy_action)
        assert 0.45 < action.std() < 0.7 and np.abs(action).max() <= 1.0
    else:
        np.testing.assert_allclose(action, policy_action, atol=1e-6)


def test_correlated_exploration_noise_is_standard_normal_with_lag_k_correlation_rho_to_the_k():
    """An AR(1) chain from N(0, 1) stays N(0, 1) and correlates rho^k with itself k steps on:
    sample moments over 4096 x 2 chains of 40 steps (standard errors about 0.01)."""
    rho = 0.9
    noise = [jax.random.normal(jax.random.PRNGKey(0), (4096, 2))]
    for key in jax.random.split(jax.random.PRNGKey(1), 40):
        noise.append(exploration_noise(rho, noise[-1], key))
    noise = np.asarray(noise)
    assert abs(noise.mean()) < 0.02 and abs(noise.std() - 1.0) < 0.02
    for lag in (1, 5, 20):
        corr = np.mean(noise[lag:] * noise[:-lag])
        assert corr == pytest.approx(rho**lag, abs=0.02)
    white = exploration_noise(0.0, noise[-1], jax.random.PRNGKey(2))
    np.testing.assert_array_equal(white, jax.random.normal(jax.random.PRNGKey(2), (4096, 2)))


def test_collect_acts_with_the_noise_it_keeps_per_env():
    """With noise_correlation the stored actions are the actor's samples at the kept noise,
    and the kept noise follows its AR(1) chain from one step to the next."""
    env = mjx_harvest.make("point_reach")
    config = SACConfig().validated(num_envs=8, buffer_size=16, total_env_steps=80, hidden=(8, 8),
                                   learning_starts=0, normalize_obs=False, noise_correlation=0.8)
    setup = make_setup(config, env)
    ts = init(config, env, jax.random.PRNGKey(0))
    step = jax.jit(lambda s: collect(setup, s))
    first, _ = step(ts)
    second, _ = step(first)
    for before, after, rows in ((ts, first, slice(0, 8)), (first, second, slice(8, 16))):
        want, _ = setup.networks.sample_with(after.actor_params, before.env_state.obs, after.noise)
        np.testing.assert_allclose(after.buffer.data.action[rows], want, atol=1e-6)
    _, act_key, _ = jax.random.split(first.key, 3)
    np.testing.assert_allclose(second.noise, exploration_noise(0.8, first.noise, act_key), atol=1e-6)


def test_guided_envs_follow_the_scripted_controller_and_stay_out_of_the_returns():
    """point_reach's guide heads for the goal at full speed: with no noise the first two of
    four envs store exactly that action; the others the uniform warm-up's. A 2-step episode
    ends in every env at once, and only the two unguided ones count in the returns."""
    env = mjx_harvest.make("point_reach", episode_steps=2)
    config = SACConfig().validated(num_envs=4, buffer_size=8, total_env_steps=40, hidden=(8, 8),
                                   learning_starts=100, guide_envs=2, guide_noise=0.0)
    setup = make_setup(config, env)
    ts = init(config, env, jax.random.PRNGKey(0))
    obs = np.asarray(ts.env_state.obs)
    step = jax.jit(lambda s: collect(setup, s))
    ts, _ = step(ts)
    by_hand = np.clip((obs[:, 2:] - obs[:, :2]) / (1.0 * 0.1), -1.0, 1.0)  # (goal - position) / reach
    action = np.asarray(ts.buffer.data.action[:4])
    np.testing.assert_allclose(action[:2], by_hand[:2], atol=1e-6)
    assert not np.allclose(action[2:], by_hand[2:], atol=1e-2)
    returns = np.asarray(ts.buffer.data.reward[:4])
    ts, metrics = step(ts)
    returns = returns + np.asarray(ts.buffer.data.reward[4:8])
    assert float(metrics["episodes"]) == 2.0
    assert float(metrics["returns_sum"]) == pytest.approx(returns[2:].sum(), rel=1e-6)


def test_guide_noise_has_its_standard_deviation():
    env = mjx_harvest.make("point_reach", arena_m=0.01)  # goals within reach: the guide acts well inside [-1, 1]
    config = SACConfig().validated(num_envs=512, buffer_size=512, total_env_steps=5120, hidden=(8, 8),
                                   learning_starts=0, guide_envs=511, guide_noise=0.05)
    setup = make_setup(config, env)
    ts = init(config, env, jax.random.PRNGKey(1))
    exact = np.asarray(jax.vmap(env.guide_action)(ts.env_state))
    ts, _ = jax.jit(lambda s: collect(setup, s))(ts)
    noise = np.asarray(ts.buffer.data.action[:511]) - exact[:511]
    assert np.abs(exact).max() < 0.3 and abs(noise.mean()) < 0.01 and noise.std() == pytest.approx(0.05, rel=0.1)


def test_guide_envs_need_a_task_with_a_scripted_controller():
    config = SACConfig().validated(num_envs=2, buffer_size=8, total_env_steps=20, hidden=(8, 8), guide_envs=1)
    with pytest.raises(NotImplementedError, match="guide_envs=0"):
        init(config, Cliff(), jax.random.PRNGKey(0))


def test_the_buffer_keeps_the_guides_action_where_the_actor_is_pulled_toward_it():
    """With ``bc_target="guide"`` every buffered transition carries the scripted controller's
    action at its state (point_reach's, worked out by hand) beside the action taken there
    (the uniform warm-up's); otherwise the buffer has no such field."""
    env = mjx_harvest.make("point_reach")
    config = SACConfig().validated(num_envs=4, buffer_size=8, total_env_steps=40, hidden=(8, 8),
                                   learning_starts=100, bc_weight=1.0, bc_target="guide")
    setup = make_setup(config, env)
    ts = init(config, env, jax.random.PRNGKey(0))
    obs = np.asarray(ts.env_state.obs)
    ts, _ = jax.jit(lambda s: collect(setup, s))(ts)
    by_hand = np.clip((obs[:, 2:] - obs[:, :2]) / (1.0 * 0.1), -1.0, 1.0)
    np.testing.assert_allclose(ts.buffer.data.guide_action[:4], by_hand, atol=1e-6)
    assert not np.allclose(ts.buffer.data.action[:4], by_hand, atol=1e-2)
    assert init(config.validated(bc_target="buffer"), env, jax.random.PRNGKey(0)).buffer.data.guide_action is None


@pytest.mark.parametrize("decay, weights", [(0, [4.0, 4.0, 4.0, 4.0]), (200, [4.0, 4.0, 2.0, 0.0])])
def test_the_behaviour_cloning_weight_fades_linearly_from_learning_starts(decay, weights):
    # env steps 0 and 100 (= learning_starts): the full 4; 200: half of the 200 steps gone; 400: none left.
    config = SACConfig(bc_weight=4.0, bc_decay_env_steps=decay, learning_starts=100)
    got = [float(config.bc_weight_at(jnp.asarray(steps))) for steps in (0, 100, 200, 400)]
    np.testing.assert_allclose(got, weights, rtol=1e-6)


def _actor_gap_to_guide(bc_target: str) -> float:
    """Mean |mode(obs) - guide(obs)| on fresh point_reach states after 400 updates with a
    strong behaviour-cloning pull toward ``bc_target``, on a buffer of uniform actions."""
    env = mjx_harvest.make("point_reach", arena_m=0.05)  # goals within reach: the guide's actions inside (-1, 1)
    config = SACConfig().validated(num_envs=64, buffer_size=1024, total_env_steps=64 * 30, hidden=(32, 32),
                                   learning_starts=64 * 30, batch_size=128, bc_weight=100.0,
                                   bc_target=bc_target, learning_rate=1e-3, normalize_obs=False)
    setup = make_setup(config, env)
    ts = init(config, env, jax.random.PRNGKey(0))
    ts = jax.lax.fori_loop(0, 16, lambda _, s: collect(setup, s)[0], ts)
    ts = jax.jit(lambda s: jax.lax.fori_loop(0, 400, lambda _, t: update(setup, t)[0], s))(ts)
    state = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(1), 256))
    gap = setup.networks.mode(ts.actor_params, state.obs) - jax.vmap(env.guide_action)(state)
    return float(jnp.mean(jnp.abs(gap)))


def test_kickstarting_pulls_the_actor_to_the_guide_not_to_the_actions_taken():
    """The buffer holds only uniform random actions: pulled toward them the actor stays near
    0, far from the guide; pulled toward the guide's labels it learns the guide."""
    toward_guide, toward_buffer = _actor_gap_to_guide("guide"), _actor_gap_to_guide("buffer")
    assert toward_guide < 0.1 < toward_buffer


def _first_update_steps(actor_lr_scale: float) -> tuple[float, float]:
    """(largest actor, largest critic) parameter change of one update on a filled buffer."""
    env = mjx_harvest.make("point_reach")
    config = SACConfig().validated(num_envs=64, buffer_size=64, total_env_steps=640, hidden=(8, 8),
                                   learning_starts=0, batch_size=32, actor_lr_scale=actor_lr_scale)
    setup = make_setup(config, env)
    ts, _ = collect(setup, init(config, env, jax.random.PRNGKey(0)))
    after, _ = update(setup, ts)
    largest = lambda new, old: max(float(jnp.max(jnp.abs(a - b))) for a, b in
                                   zip(jax.tree.leaves(new), jax.tree.leaves(old)))
    return largest(after.actor_params, ts.actor_params), largest(after.critic_params, ts.critic_params)


def test_actor_lr_scale_scales_the_actors_steps_only():
    """Adam's first step moves each parameter by about its rate, whatever the gradient's size."""
    actor, critic = _first_update_steps(1.0)
    slow_actor, slow_critic = _first_update_steps(0.1)
    assert actor == pytest.approx(1e-4, rel=0.05)
    assert slow_actor == pytest.approx(0.1 * actor, rel=0.01)  # float32 parameters round the step
    assert slow_critic == pytest.approx(critic, rel=1e-6)


# ---------------------------------------------------------------------------------------
# Learning on point_reach: random policy about -50 per episode, a good one about -4.

LEARN = dict(num_envs=16, total_env_steps=16 * 1500, buffer_size=20_000, batch_size=128,
             learning_rate=1e-3, updates_per_step=2, learning_starts=1000, hidden=(64, 64),
             init_alpha=0.1, eval_episodes=16, chunk_train_steps=250)
THRESHOLD = -12.0


@pytest.fixture(scope="module")
def point_reach():
    return mjx_harvest.make("point_reach")


def test_untrained_policy_is_below_the_threshold(point_reach):
    config = SACConfig().validated(**LEARN)
    ts = init(config, point_reach, jax.random.PRNGKey(0))
    scores = jax.jit(lambda s, k: evaluate_policy(config, point_reach, s, k)["score"])(ts, jax.random.PRNGKey(1))
    assert scores.shape == (16,) and float(jnp.mean(scores)) < -30.0


def test_sac_learns_point_reach(point_reach):
    config = SACConfig().validated(**LEARN)
    reports = []
    train = jax.jit(make_train(config, point_reach, on_progress=lambda s, m: reports.append(int(s))))
    ts, metrics = train(jax.random.PRNGKey(0))
    eval_return = float(metrics["eval_return"])
    jax.effects_barrier()
    print(f"SAC point_reach eval return {eval_return:.2f}; per-chunk training returns "
          f"{np.round(np.asarray(metrics['episode_return']), 1)}")
    assert eval_return > THRESHOLD
    assert int(ts.env_steps) == 16 * 1500
    # Updates start at train step ceil(1000 / 16) = 63 (env step 1008): 1438 steps of 2.
    assert int(ts.update_steps) == 2 * (1500 - math.ceil(1000 / 16) + 1)
    assert sorted(reports) == [4000 * i for i in range(1, 7)]
    returns = np.asarray(metrics["episode_return"])
    assert returns.shape == (6,) and returns[-1] > returns[0] + 10
    for name in ("critic_loss", "actor_loss", "alpha_loss", "alpha", "q_mean"):
        assert metrics[name].shape == (6,) and np.all(np.isfinite(metrics[name])), name


def test_vmap_over_seeds(point_reach):
    config = SACConfig().validated(**{**LEARN, "total_env_steps": 16 * 1000, "chunk_train_steps": 500})
    keys = jax.random.split(jax.random.PRNGKey(1), 2)
    ts, metrics = jax.jit(jax.vmap(make_train(config, point_reach)))(keys)
    assert metrics["eval_return"].shape == (2,) and metrics["episode_return"].shape == (2, 2)
    assert ts.env_steps.shape == (2,) and ts.log_alpha.shape == (2,)
    returns = np.asarray(metrics["eval_return"])
    assert returns[0] != returns[1] and np.all(returns > THRESHOLD), returns


@pytest.mark.parametrize("n_step", [1, 3])
def test_chunk_traces_once(point_reach, n_step):
    config = SACConfig().validated(num_envs=4, total_env_steps=400, buffer_size=66, batch_size=8,
                                   hidden=(8, 8), learning_starts=8, chunk_train_steps=3, n_step=n_step)
    chunked = make_chunked(config, point_reach)
    traces = []

    def counted(ts):
        traces.append(1)
        return chunked.chunk(ts)

    chunk = jax.jit(counted)
    ts = jax.jit(chunked.init)(jax.random.PRNGKey(0))
    ts, _ = chunk(ts)
    ts, metrics = chunk(ts)
    assert int(ts.env_steps) == 24 and int(ts.update_steps) > 0
    assert len(traces) == 1 and ts.buffer.capacity == (66 if n_step == 1 else 64)
    assert np.isfinite(float(metrics["critic_loss"]))

# ---------------------------------------------------------------------------------------
# Config checks.


@pytest.mark.parametrize("field, value", [
    ("learning_rate", 0.0), ("actor_lr_scale", 0.0), ("gamma", 0.0), ("gamma", 1.5), ("tau", 0.0),
    ("tau", 2.0),
    ("batch_size", 0), ("buffer_size", 8), ("num_envs", 0), ("updates_per_step", 0),
    ("learning_starts", -1), ("init_alpha", -0.1), ("grad_clip_norm", 0.0),
    ("total_env_steps", 4), ("eval_episodes", 0), ("chunk_train_steps", 0), ("reward_scale", 0.0),
    ("hidden", (64, 0)), ("batch_size", 1.5), ("normalize_obs", 1), ("target_entropy_per_dim", 0.7),
    ("guide_envs", -1), ("guide_envs", 16), ("guide_noise", -0.1), ("bc_target", "teacher"),
    ("bc_decay_env_steps", -1),
])
def test_bad_config_raises_naming_the_field(field, value):
    base = SACConfig().validated(num_envs=16, buffer_size=1000)
    with pytest.raises(ValueError, match=repr(field)):
        base.validated(**{field: value})


@pytest.mark.parametrize("per_dim", [-1.0, -2.5])
def test_the_temperature_targets_the_entropy_per_action_dimension(per_dim, point_reach):
    setup = make_setup(SACConfig(target_entropy_per_dim=per_dim), point_reach)
    assert setup.target_entropy == pytest.approx(per_dim * point_reach.action_size)


def test_edge_values_are_accepted_and_constructed_configs_are_checked(point_reach):
    SACConfig().validated(gamma=1.0, tau=1.0, learning_starts=0, buffer_size=32, num_envs=32)
    with pytest.raises(ValueError, match="'gamma'"):
        make_train(SACConfig(gamma=1.5), point_reach)
    assert math.isclose(SACConfig().learning_rate, 1e-4) and SACConfig().batch_size == 128
