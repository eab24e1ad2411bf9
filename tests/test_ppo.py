"""PPO: GAE against a Python loop, the surrogate against hand-worked numbers, learning on
point_reach, no retracing of the chunk function, config checks, truncation bookkeeping."""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from jax.scipy.stats import norm as scipy_norm

import mjx_harvest
from mjx_harvest.agents.ppo import PPOConfig, make_chunked, make_inference_fn, make_train, policy_params
from mjx_harvest.agents.ppo.losses import clipped_surrogate, compute_gae, ppo_loss, value_loss
from mjx_harvest.agents.ppo.networks import gaussian_entropy, gaussian_log_prob
from mjx_harvest.agents.ppo.train import evaluate_policy, make_networks, make_optimizer, rollout, update
from mjx_harvest.agents.running_stats import normalize, update_stats
from mjx_harvest.config import ConfigError

# Learns point_reach on 2 cores in about 2 s per seed (200k env steps, 390 train steps); 10
# seeds tried reached eval returns from -3.7 to -7.7 (random policy about -50, good about -4).
LEARN = dict(num_envs=32, unroll_length=16, num_minibatches=4, update_epochs=4, learning_rate=3e-4,
             gamma=0.99, gae_lambda=0.95, hidden=(64, 64), total_env_steps=200_000, eval_episodes=32,
             chunk_train_steps=39)
LEARN_THRESHOLD = -12.0
# A small config for the tests that only exercise the machinery.
TINY = dict(num_envs=4, unroll_length=8, num_minibatches=2, update_epochs=1, hidden=(16, 16),
            total_env_steps=64, eval_episodes=4, chunk_train_steps=2)


@pytest.fixture(scope="module")
def env():
    return mjx_harvest.make("point_reach")


def gae_reference(rewards, values, next_values, terminations, truncations, gamma, lam):
    """GAE as a plain double loop, the textbook way."""
    T, B = rewards.shape
    advantages = np.zeros((T, B))
    for b in range(B):
        following = 0.0  # A_{t+1}
        for t in reversed(range(T)):
            if terminations[t, b]:
                delta = rewards[t, b] - values[t, b]  # nothing after a real end
            else:  # a time-limit end still has a future: bootstrap from V(final obs)
                delta = rewards[t, b] + gamma * next_values[t, b] - values[t, b]
            if terminations[t, b] or truncations[t, b]:
                following = 0.0  # the next step belongs to another episode
            advantages[t, b] = delta + gamma * lam * following
            following = advantages[t, b]
    return advantages, advantages + values


def test_gae_matches_python_loop():
    rng = np.random.default_rng(0)
    T, B = 17, 5
    rewards, values, next_values = (rng.normal(size=(T, B)) for _ in range(3))
    terminations = (rng.uniform(size=(T, B)) < 0.1).astype(np.float32)
    truncations = ((rng.uniform(size=(T, B)) < 0.1) & (terminations == 0)).astype(np.float32)
    assert terminations.sum() > 0 and truncations.sum() > 0
    args = (rewards, values, next_values, terminations, truncations, 0.97, 0.9)
    advantages, returns = jax.jit(compute_gae, static_argnums=(5, 6))(*map(jnp.asarray, args[:5]), 0.97, 0.9)
    expected_adv, expected_ret = gae_reference(*args)
    np.testing.assert_allclose(advantages, expected_adv, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(returns, expected_ret, rtol=1e-5, atol=1e-6)
    # Treating truncations as terminations gives other advantages (the distinction matters).
    as_terminal, _ = compute_gae(*map(jnp.asarray, args[:3]), jnp.maximum(terminations, truncations),
                                 jnp.zeros((T, B)), 0.97, 0.9)
    assert not np.allclose(as_terminal, expected_adv, rtol=1e-3)


def test_clipped_surrogate_by_hand():
    ratio = jnp.array([1.5, 0.5, 0.5, 1.5, 1.0])
    advantage = jnp.array([2.0, -1.0, 2.0, -1.0, 3.0])
    # 1.5 * 2 = 3.0 against clip(1.5) * 2 = 1.2 * 2 = 2.4 -> 2.4 (no credit beyond 1 + eps)
    # 0.5 * -1 = -0.5 against 0.8 * -1 = -0.8 -> -0.8 (no credit for shrinking below 1 - eps)
    # 0.5 * 2 = 1.0 against 0.8 * 2 = 1.6 -> 1.0 (the pessimistic, unclipped term)
    # 1.5 * -1 = -1.5 against 1.2 * -1 = -1.2 -> -1.5 (the pessimistic, unclipped term)
    # 1.0 * 3 = 3.0 -> 3.0 (inside the trust region nothing is clipped)
    expected = [2.4, -0.8, 1.0, -1.5, 3.0]
    np.testing.assert_allclose(clipped_surrogate(ratio, advantage, 0.2), expected, rtol=1e-6)
    # Value clipping: V = 2 from old 0, return 3, eps 0.2: unclipped error (2 - 3)^2 = 1, clipped
    # V = 0.2 gives (0.2 - 3)^2 = 7.84; the larger one counts: 0.5 * 7.84 = 3.92 (else 0.5).
    v, old, ret = jnp.array([2.0]), jnp.array([0.0]), jnp.array([3.0])
    np.testing.assert_allclose(value_loss(v, old, ret, 0.2, True), 3.92, rtol=1e-6)
    np.testing.assert_allclose(value_loss(v, old, ret, 0.2, False), 0.5, rtol=1e-6)


def test_learns_point_reach_on_two_seeds(env):
    config = PPOConfig().validated(**LEARN)
    train = jax.jit(jax.vmap(make_train(config, env)))
    train_state, metrics = train(jax.random.split(jax.random.PRNGKey(0), 2))
    assert metrics["eval_return"].shape == (2,)
    chunks = -(-config.num_train_steps // config.chunk_train_steps)  # 390 steps: 10 of 39
    assert metrics["loss"].shape == (2, chunks) and metrics["approx_kl"].shape == (2, chunks)
    assert train_state.train_steps.shape == (2,) and list(train_state.train_steps) == [config.num_train_steps] * 2
    eval_return = np.asarray(metrics["eval_return"])
    assert np.all(eval_return > LEARN_THRESHOLD), eval_return
    assert eval_return[0] != eval_return[1]  # the seeds really differ
    # Training returns of finished episodes improve from the first chunk to the last.
    for seed in range(2):
        returns = np.asarray(metrics["episode_return"][seed])
        assert returns[-1] > returns[0] + 10, returns
    # The bar means something: the untrained deterministic policy is far below it.
    untrained = make_chunked(config, env).init(jax.random.PRNGKey(0))
    scores = jax.jit(evaluate_policy, static_argnums=(0, 1))(config, env, untrained, jax.random.PRNGKey(1))["score"]
    assert float(scores.mean()) < LEARN_THRESHOLD - 15


def test_chunk_traces_once(env):
    chunked = make_chunked(PPOConfig().validated(**TINY), env)
    traces = []

    def counted(train_state):
        traces.append(1)
        return chunked.chunk(train_state)

    chunk = jax.jit(counted)
    state, row = chunk(chunked.init(jax.random.PRNGKey(0)))
    state, row = chunk(state)
    assert len(traces) == 1
    assert int(state.train_steps) == 4 and int(row["train_steps"]) == 4
    assert int(row["env_steps"]) == 4 * TINY["num_envs"] * TINY["unroll_length"]
    assert row["loss"].shape == () and np.isfinite(row["loss"])


def test_whole_run_reports_progress_from_inside(env):
    config = PPOConfig().validated(**{**TINY, "total_env_steps": 5 * 32})  # 5 steps: chunks 2, 2, 1
    progress = []
    _, metrics = jax.jit(make_train(config, env, lambda steps, row: progress.append(int(steps))))(
        jax.random.PRNGKey(0))
    jax.effects_barrier()
    assert progress == [64, 128, 160] and metrics["loss"].shape == (3,)


def test_bad_config_names_the_field():
    with pytest.raises(ValueError, match="learning_rate"):
        PPOConfig().validated(learning_rate=-1.0)
    with pytest.raises(ConfigError, match="gamma"):
        PPOConfig().validated(gamma=1.5)
    with pytest.raises(ValueError, match=r"num_minibatches.*num_envs \* unroll_length"):
        PPOConfig().validated(num_envs=6, unroll_length=5, num_minibatches=4)  # 30 % 4 != 0
    with pytest.raises(ValueError, match="num_envs"):
        PPOConfig().validated(num_envs=2.5)  # wrong type
    assert PPOConfig().validated(num_envs=6, unroll_length=5, num_minibatches=3).batch_size == 30


def test_rollout_separates_truncation_from_termination():
    env = mjx_harvest.make("point_reach", episode_steps=3)
    config = PPOConfig().validated(**{**TINY, "unroll_length": 7})
    state = make_chunked(config, env).init(jax.random.PRNGKey(0))
    networks = make_networks(config, env)
    _, transitions = rollout(config, env, networks, state)
    assert transitions.obs.shape == (7, 4, 4) and transitions.action.shape == (7, 4, 2)
    expected = np.zeros((7, 4))
    expected[[2, 5]] = 1.0  # the 3rd and 6th steps end 3-step episodes at their time limit
    np.testing.assert_array_equal(transitions.truncation, expected)
    np.testing.assert_array_equal(transitions.termination, 0.0)
    # At a time-limit end next_value is V(last obs of the old episode), not of the fresh one.
    fresh_value = transitions.value[3]
    assert not np.allclose(transitions.next_value[2], fresh_value)
    np.testing.assert_allclose(transitions.next_value[:2], transitions.value[1:3], rtol=1e-5)
    # next_obs is the observation each step led to: the next one acted on, but at the time
    # limit the old episode's last, not the fresh episode's first.
    np.testing.assert_array_equal(transitions.next_obs[:2], transitions.obs[1:3])
    assert not np.allclose(transitions.next_obs[2], transitions.obs[3])


def test_inference_fn_folds_in_normalisation(env):
    config = PPOConfig().validated(**TINY)
    networks = make_networks(config, env)
    params = policy_params(make_chunked(config, env).init(jax.random.PRNGKey(0)))
    stats = update_stats(params.obs_stats, jax.random.normal(jax.random.PRNGKey(1), (100, 4)) * 3.0 + 5.0)
    params = params.replace(obs_stats=stats)
    obs = jnp.array([[5.0, 2.0, 8.0, 5.0]])
    act = make_inference_fn(networks)
    mean, _ = networks.policy.apply(params.policy, (obs - stats.mean) / stats.std)
    np.testing.assert_allclose(act(params, obs, jax.random.PRNGKey(2), True), jnp.clip(mean, -1, 1), rtol=1e-5)
    raw_mean, _ = networks.policy.apply(params.policy, obs)
    assert not np.allclose(mean, raw_mean)  # normalisation did change the input
    sampled = act(params, jnp.repeat(obs, 256, axis=0), jax.random.PRNGKey(3), False)
    assert sampled.shape == (256, 2) and float(jnp.abs(sampled).max()) <= 1.0
    assert float(sampled.std()) > 0.3  # stochastic: std 1 before clipping


@pytest.mark.parametrize("ceiling, expected, slope", [(-3.0, -3.0, 0.0), (-1.0, -1.5, 1.0)])
def test_log_std_ceiling_caps_the_std_and_its_gradient(env, ceiling, expected, slope):
    config = PPOConfig().validated(**TINY, init_log_std=-1.5, max_log_std=ceiling)
    networks = make_networks(config, env)
    policy, obs = networks.init(jax.random.PRNGKey(0)).policy, jnp.zeros((1, env.observation_size))
    _, log_std = networks.policy.apply(policy, obs)
    np.testing.assert_array_equal(log_std, np.full(env.action_size, expected, np.float32))
    # d entropy / d log_std parameter: 1 per axis below the ceiling, 0 above it.
    grads = jax.grad(lambda p: gaussian_entropy(networks.policy.apply(p, obs)[1]))(policy)
    np.testing.assert_array_equal(grads["params"]["log_std"], np.full(env.action_size, slope, np.float32))
    with pytest.raises(ConfigError, match="max_log_std"):
        PPOConfig().validated(max_log_std=float("nan"))


def test_gaussian_log_prob_and_entropy_match_scipy():
    mean, log_std = jnp.array([[0.3, -1.0]]), jnp.array([-0.5, 0.2])
    action = jnp.array([[1.1, -0.4]])
    expected = scipy_norm.logpdf(action, mean, jnp.exp(log_std)).sum(axis=-1)
    np.testing.assert_allclose(gaussian_log_prob(mean, log_std, action), expected, rtol=1e-6)
    # Entropy of N(m, s^2) per axis: 0.5 log(2 pi e s^2).
    expected_entropy = sum(0.5 * np.log(2 * np.pi * np.e * np.exp(2 * ls)) for ls in (-0.5, 0.2))
    np.testing.assert_allclose(gaussian_entropy(log_std), expected_entropy, rtol=1e-6)


def reference_update(config, networks, state, transitions):
    """``update`` with one minibatch an epoch, written out as a loop: the statistics joined
    before or after, the advantages of the acting values or of each epoch's value network."""
    stats = update_stats(state.obs_stats, transitions.obs) if config.obs_stats_before_update else state.obs_stats
    optimizer = make_optimizer(config)
    params, opt_state = state.params, state.opt_state
    flat = lambda x: x.reshape(config.batch_size, *x.shape[2:])  # noqa: E731
    for _ in range(config.update_epochs):
        values, next_values = transitions.value, transitions.next_value
        if config.recompute_advantages:
            values, next_values = (networks.value.apply(params.value, normalize(stats, o))
                                   for o in (transitions.obs, transitions.next_obs))
        advantages, returns = compute_gae(transitions.reward, values, next_values, transitions.termination,
                                          transitions.truncation, config.gamma, config.gae_lambda)
        batch = {"obs": flat(normalize(stats, transitions.obs)), "action": flat(transitions.action),
                 "log_prob": flat(transitions.log_prob), "value": flat(transitions.value),
                 "advantage": flat(advantages), "return": flat(returns)}
        grads, _ = jax.grad(ppo_loss, has_aux=True)(params, networks, batch, config.clip_eps, config.value_clip,
                                                    config.entropy_coef, config.value_coef)
        updates, opt_state = optimizer.update(grads, opt_state, params)
        params = optax.apply_updates(params, updates)
    if not config.obs_stats_before_update:
        stats = update_stats(stats, transitions.obs)
    return params, stats


@pytest.mark.parametrize("stats_first", [False, True])
@pytest.mark.parametrize("recompute", [False, True])
def test_update_orders_statistics_and_advantages_as_configured(env, stats_first, recompute):
    config = PPOConfig().validated(**{**TINY, "num_minibatches": 1, "update_epochs": 3, "learning_rate": 1e-2,
                                      "obs_stats_before_update": stats_first, "recompute_advantages": recompute})
    networks = make_networks(config, env)
    state, transitions = rollout(config, env, networks, make_chunked(config, env).init(jax.random.PRNGKey(0)))
    updated, _ = jax.jit(update, static_argnums=(0, 1, 2))(config, networks, make_optimizer(config), state,
                                                            transitions)
    expected_params, expected_stats = reference_update(config, networks, state, transitions)
    close = lambda a, b: np.testing.assert_allclose(a, b, rtol=2e-4, atol=1e-6)  # noqa: E731
    jax.tree.map(close, updated.params, expected_params)
    jax.tree.map(close, updated.obs_stats, expected_stats)
    # Each setting changes the outcome: the other ordering, or the other advantages, do not match.
    for other in (config.validated(obs_stats_before_update=not stats_first),
                  config.validated(recompute_advantages=not recompute)):
        other_params, _ = reference_update(other, networks, state, transitions)
        differs = jax.tree.map(lambda a, b: not np.allclose(a, b, rtol=2e-4, atol=1e-6),
                               updated.params.policy, other_params.policy)
        assert any(jax.tree.leaves(differs))
