"""n-step transitions drawn from the replay buffer of one-step transitions.

A train step adds its N envs' transitions side by side (``replay.add``), so in a buffer
whose capacity is a multiple of N an env's next transition sits N slots after its last
(modulo the capacity). ``sample_n_step`` draws start slots uniformly, as ``replay.sample``
does, and follows each start's env up to n - 1 steps further, stopping after a step that
ended the episode (terminated or truncated) or at the newest transition written. The m <= n
steps it took give the transition

    reward = sum_{k < m} gamma^k r_k,   next_obs = next_obs_{m-1},
    terminated = terminated_{m-1},      steps = m,
    guide_action = guide_action_0 (where the buffer keeps it),

whose soft Bellman target is ``reward + gamma^m (1 - terminated) V(next_obs)``. As in most
n-step off-policy learners, the rewards after the first step are those the behaviour policy
collected, uncorrected, and the entropy bonus enters only at the bootstrap.
Shapes: B the batch, n the steps.
"""

import jax
import jax.numpy as jnp

from mjx_harvest.agents.sac import replay
from mjx_harvest.agents.sac.losses import Transition


def follow_slots(buffer: replay.ReplayBuffer, start: jax.Array, n: int, stride: int) -> tuple[jax.Array, jax.Array]:
    """(slots [B, n], written [B, n] bool): the slots ``start + k * stride`` (k < n, modulo the
    capacity) of each start [B], and whether each was written after its start (not past the
    newest transition)."""
    k = jnp.arange(n)
    slots = (start[:, None] + k * stride) % buffer.capacity
    age = (buffer.insert_index - 1 - start) % buffer.capacity  # slots written after the start
    return slots, k * stride <= age[:, None]


def n_step_transition(steps: Transition, written: jax.Array, gamma: float) -> tuple[Transition, jax.Array]:
    """(transition [B], steps taken m [B] float) from ``steps`` [B, n] of one env each,
    one-step transitions in time order, of which ``written`` [B, n] are real. Step k counts
    while every earlier step is real and none ended the episode."""
    n = written.shape[1]
    continues = jnp.cumprod(1.0 - steps.ended, axis=1)  # [B, n]: no end up to and including k
    before = jnp.concatenate([jnp.ones_like(continues[:, :1]), continues[:, :-1]], axis=1)
    taken = before * jnp.cumprod(written.astype(before.dtype), axis=1)  # [B, n]
    m = jnp.sum(taken, axis=1)
    last = (m - 1).astype(jnp.int32)
    pick = jax.vmap(lambda x, i: x[i])
    reward = jnp.sum(taken * gamma ** jnp.arange(n) * steps.reward, axis=1)
    guide_action = None if steps.guide_action is None else steps.guide_action[:, 0]
    return Transition(obs=steps.obs[:, 0], action=steps.action[:, 0], reward=reward,
                      next_obs=pick(steps.next_obs, last), terminated=pick(steps.terminated, last),
                      ended=pick(steps.ended, last), guide_action=guide_action), m


def sample_n_step(buffer: replay.ReplayBuffer, key: jax.Array, batch_size: int, n: int, stride: int,
                  gamma: float) -> tuple[Transition, jax.Array]:
    """``batch_size`` n-step transitions [B] and their steps m [B] (module docstring), from
    start slots drawn as ``replay.sample`` draws them; ``stride`` is the number of envs
    adding to the buffer (its capacity a multiple of it). n = 1 gives ``replay.sample``'s
    transitions with m = 1."""
    start = replay.sample_slots(buffer, key, batch_size)
    slots, written = follow_slots(buffer, start, n, stride)
    steps = jax.tree.map(lambda store: store[slots], buffer.data)
    return n_step_transition(steps, written, gamma)
