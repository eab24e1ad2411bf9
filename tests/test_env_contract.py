"""The contract every registered env keeps: jit, vmap, shapes, finite values, determinism
for a key, and no retrace on a second call."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mjx_harvest
from conftest import FAST_HARVEST
from mjx_harvest.wrappers import AutoReset, Batched

# Per task, overrides that keep the contract test CPU-sized without changing what it checks;
# harvest's and the batch size are the other tests' (conftest.FAST_HARVEST, four episodes),
# so that the programs here reuse their env's traces.
CONTRACT_OVERRIDES = {"harvest": FAST_HARVEST, "ball_balance": dict(episode_s=0.05)}
BATCH = 4


def _finite(tree) -> bool:
    return all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves(tree) if jnp.issubdtype(x.dtype, jnp.floating))


@pytest.fixture(scope="module", params=mjx_harvest.registered_names())
def contract(request):
    name = request.param
    env = mjx_harvest.make(name, **CONTRACT_OVERRIDES.get(name, {}))
    batched = Batched(AutoReset(env), BATCH)
    traces = {"step": 0}

    def counted_step(state, action):
        traces["step"] += 1
        return batched.step(state, action)

    return env, batched, jax.jit(batched.reset), jax.jit(counted_step), traces


def _actions(env, key):
    shape = (BATCH, env.action_size) if env.num_agents == 1 else (BATCH, env.num_agents, env.action_size)
    return jax.random.uniform(key, shape, minval=-1.0, maxval=1.0)


def test_shapes_and_finite_values(contract):
    env, _, reset, step, _ = contract
    state = reset(jax.random.PRNGKey(0))
    agent_axis = () if env.num_agents == 1 else (env.num_agents,)
    assert state.obs.shape == (BATCH, *agent_axis, env.observation_size)
    names = [name for name, _ in env.observation_blocks]  # the parts a warm start matches by name
    assert len(set(names)) == len(names) and sum(size for _, size in env.observation_blocks) == env.observation_size
    assert state.reward.shape == (BATCH, *agent_axis)
    assert state.done.shape == (BATCH,)
    for i in range(env.episode_length + 1):  # crosses an auto-reset
        state = step(state, _actions(env, jax.random.PRNGKey(i)))
        assert state.obs.shape == (BATCH, *agent_axis, env.observation_size)
        assert _finite(state.obs) and _finite(state.reward) and _finite(state.metrics)
        assert set(np.unique(np.asarray(state.done))) <= {0.0, 1.0}


def test_same_key_same_episode(contract):
    env, _, reset, step, _ = contract
    a, b = reset(jax.random.PRNGKey(7)), reset(jax.random.PRNGKey(7))
    np.testing.assert_array_equal(a.obs, b.obs)
    action = _actions(env, jax.random.PRNGKey(1))
    np.testing.assert_array_equal(step(a, action).obs, step(b, action).obs)
    other = reset(jax.random.PRNGKey(8))
    assert not np.array_equal(a.obs, other.obs)


def test_no_retrace_on_second_call(contract):
    env, _, reset, step, traces = contract
    state = reset(jax.random.PRNGKey(3))
    before = traces["step"]
    state = step(state, _actions(env, jax.random.PRNGKey(0)))  # input from reset
    state = step(state, _actions(env, jax.random.PRNGKey(1)))  # input from step
    state = step(state, _actions(env, jax.random.PRNGKey(2)))
    assert traces["step"] - before <= 1


def test_vmap_matches_single_env(contract):
    env, batched, reset, step, _ = contract
    key = jax.random.PRNGKey(11)
    state = reset(key)
    single = jax.jit(env.reset)(jax.random.split(key, BATCH)[1])
    np.testing.assert_allclose(state.obs[1], single.obs, rtol=1e-5, atol=1e-6)
