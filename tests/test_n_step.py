"""n-step SAC targets: the sampler against a plain Python loop over each env's history,
n = 1 against the one-step sampler, and the buffer capacity they need."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_harvest.agents.sac import replay
from mjx_harvest.agents.sac.losses import Transition
from mjx_harvest.agents.sac.n_step import follow_slots, n_step_transition, sample_n_step
from mjx_harvest.agents.sac.train import SACConfig

NUM_ENVS, STEPS, CAPACITY, GAMMA = 3, 9, 12, 0.9  # 27 transitions into 12 slots: the ring wraps


def random_history(seed: int) -> list[Transition]:
    """[STEPS] batches of NUM_ENVS one-step transitions; obs [1] holds (step, env) as
    10 * step + env so that a transition names its origin; next_obs is its negative."""
    rng = np.random.default_rng(seed)
    history = []
    for t in range(STEPS):
        ended = (rng.random(NUM_ENVS) < 0.3).astype(np.float32)
        terminated = ended * (rng.random(NUM_ENVS) < 0.5)
        origin = 10.0 * t + np.arange(NUM_ENVS, dtype=np.float32)
        history.append(Transition(obs=jnp.asarray(origin[:, None]), action=jnp.asarray(origin[:, None]),
                                  reward=jnp.asarray(rng.normal(size=NUM_ENVS), jnp.float32),
                                  next_obs=jnp.asarray(-origin[:, None]), terminated=jnp.asarray(terminated),
                                  ended=jnp.asarray(ended)))
    return history


def filled(history: list[Transition], steps: int) -> replay.ReplayBuffer:
    """The buffer after the first ``steps`` batches of ``history``."""
    example = jax.tree.map(lambda x: x[0], history[0])
    buffer = replay.init_buffer(CAPACITY, example)
    for batch in history[:steps]:
        buffer = replay.add(buffer, batch)
    return buffer


def python_n_step(history: list[Transition], steps: int, t: int, env: int, n: int) -> tuple[float, float, float, int]:
    """(reward, next_obs, terminated, m) of the n-step transition from step t of ``env``, by
    walking its history forward through the first ``steps`` batches."""
    reward, k = 0.0, 0
    while True:
        row = jax.tree.map(lambda x: float(np.asarray(x)[env].reshape(-1)[0]), history[t + k])
        reward += GAMMA ** k * row.reward
        k += 1
        if row.ended or k == n or t + k == steps:
            return reward, row.next_obs, row.terminated, k


@pytest.mark.parametrize("n", [1, 2, 4])
@pytest.mark.parametrize("steps", [3, STEPS])  # a buffer not yet full, and one wrapped around
def test_every_slot_against_a_python_walk_over_its_env(n, steps):
    history = random_history(seed=n + steps)
    buffer = filled(history, steps)
    start = jnp.arange(int(buffer.size))
    slots, written = follow_slots(buffer, start, n, NUM_ENVS)
    got, m = jax.jit(lambda s, w: n_step_transition(s, w, GAMMA))(
        jax.tree.map(lambda store: store[slots], buffer.data), written)
    for slot in range(int(buffer.size)):
        origin = int(buffer.data.obs[slot, 0])
        t, env = divmod(origin, 10)
        reward, next_obs, terminated, k = python_n_step(history, steps, t, env, n)
        assert (int(m[slot]), float(got.obs[slot, 0])) == (k, origin)
        np.testing.assert_allclose(got.reward[slot], reward, rtol=1e-5)
        assert (float(got.next_obs[slot, 0]), float(got.terminated[slot])) == (next_obs, terminated)


def test_one_step_equals_the_one_step_sampler():
    buffer = filled(random_history(seed=0), STEPS)
    key = jax.random.PRNGKey(3)
    got, m = sample_n_step(buffer, key, 16, 1, NUM_ENVS, GAMMA)
    want = replay.sample(buffer, key, 16)
    jax.tree.map(np.testing.assert_array_equal, got, want)
    np.testing.assert_array_equal(m, 1.0)


def test_the_newest_transitions_bootstrap_after_fewer_steps():
    # After 2 batches, a start in batch 0 can take 2 steps, one in batch 1 only 1.
    history = [h.replace(ended=jnp.zeros(NUM_ENVS)) for h in random_history(seed=1)]
    buffer = filled(history, 2)
    slots, written = follow_slots(buffer, jnp.arange(6), 5, NUM_ENVS)
    _, m = n_step_transition(jax.tree.map(lambda store: store[slots], buffer.data), written, GAMMA)
    np.testing.assert_array_equal(m, [2, 2, 2, 1, 1, 1])


def test_the_guides_label_is_the_first_steps():
    # The label belongs to the start state, like the action: a 4-step transition keeps its first.
    history = [h.replace(guide_action=-h.obs) for h in random_history(seed=2)]
    got, _ = sample_n_step(filled(history, STEPS), jax.random.PRNGKey(4), 16, 4, NUM_ENVS, GAMMA)
    np.testing.assert_array_equal(got.guide_action, -got.obs)
    assert sample_n_step(filled(random_history(seed=2), STEPS), jax.random.PRNGKey(4), 4, 4, NUM_ENVS,
                         GAMMA)[0].guide_action is None


def test_n_step_cuts_the_capacity_to_a_multiple_of_num_envs():
    assert SACConfig(num_envs=3, buffer_size=8).replay_capacity == 8
    assert SACConfig(num_envs=3, buffer_size=8, n_step=2).replay_capacity == 6
    with pytest.raises(ValueError, match="'n_step'"):
        SACConfig().validated(n_step=0)
