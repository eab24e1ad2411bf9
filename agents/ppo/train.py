"""PPO training: ``init / rollout / update / train_step / make_chunked / make_train``.

``make_train(config, env)`` returns a pure ``train(key)``: ``jax.jit(train)`` is the whole run
as one XLA program and ``jax.vmap(train)`` over keys trains several seeds at once.
``make_chunked(config, env)`` gives the same train steps in chunks of
``chunk_train_steps`` for a host loop that checkpoints between chunks::

    chunked = make_chunked(config, env)
    chunk = jax.jit(chunked.chunk)
    state = chunked.init(key)
    for _ in range(10):
        state, row = chunk(state)  # compiled once
        ...  # checkpoint ``state`` with orbax

Episode ends: ``done`` from the env, split into time-limit truncations (bootstrapped from
the value of ``info['final_obs']``) and real terminations (see ``losses.compute_gae``).
"""

import dataclasses
import functools
import math
from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax
from flax import struct

from mjx_harvest.agents.ppo.losses import compute_gae, ppo_loss
from mjx_harvest.agents.ppo.networks import (
    PolicyParams,
    PPONetworks,
    PPOParams,
    gaussian_log_prob,
    make_inference_fn,
    make_ppo_networks,
    sample_action,
)
from mjx_harvest.agents import chunks
from mjx_harvest.agents.running_stats import RunningStats, init_stats, normalize, update_stats
from mjx_harvest.agents.set_encoder import sets_to_encode
from mjx_harvest.config import TaskConfig, require
from mjx_harvest.env import Env, State
from mjx_harvest.wrappers import training_env

@dataclasses.dataclass(frozen=True)
class PPOConfig(TaskConfig):
    """Static PPO settings. One train step collects ``num_envs * unroll_length`` env steps
    and runs ``update_epochs`` passes of ``num_minibatches`` Adam steps over them."""

    num_envs: int = 32
    unroll_length: int = 16
    num_minibatches: int = 4
    update_epochs: int = 4
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_eps: float = 0.2
    value_clip: bool = False  # clip value updates to clip_eps around the acting values
    entropy_coef: float = 0.0
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    normalize_advantages: bool = True  # per minibatch
    total_env_steps: int = 100_000
    normalize_obs: bool = True
    # beyond the papers: add each rollout to the observation statistics before its update, as
    # brax's PPO does, rather than after. After, the first update sees observations normalised
    # by the reset states' statistics alone (on harvest 30 to 67% of each joint feature
    # clipped at 10 std), inputs unlike any it sees later. The update's ratios are taken
    # against the stored log-probabilities of the acting policy either way.
    obs_stats_before_update: bool = False
    # beyond the papers: recompute the values, and with them the advantages and returns, with
    # the value network at the start of every epoch (Andrychowicz et al. 2021, "What matters
    # in on-policy RL?"); False: once, with the values of the acting network
    recompute_advantages: bool = False
    hidden: tuple[int, ...] = (64, 64)  # widths of both the policy's and the value's hidden layers
    init_log_std: float = 0.0
    # beyond the papers: a ceiling on the policy's log std (None: none), e.g. to fine-tune a
    # policy warm-started from a run (--init-from) with less exploration noise than it
    # learnt, so that what it does without the noise is what gets trained
    max_log_std: float | None = None
    # beyond the papers: > 0 encodes each set of like items in the observation (harvest's
    # branches and leaves with observe_obstacles) with a shared per-item MLP of this width,
    # max- and mean-pooled (agents/set_encoder.py); 0: one MLP on the flat observation
    set_width: int = 0
    eval_episodes: int = 16
    chunk_train_steps: int = 50  # train steps per chunk: progress and checkpoint interval

    def __post_init__(self):
        self.check()

    @property
    def batch_size(self) -> int:
        """Env steps per train step: num_envs * unroll_length."""
        return self.num_envs * self.unroll_length

    @property
    def num_train_steps(self) -> int:
        """Train steps in a full run: total_env_steps // batch_size."""
        return self.total_env_steps // self.batch_size

    def check(self) -> None:
        for name in ("num_envs", "unroll_length", "num_minibatches", "update_epochs", "eval_episodes",
                     "chunk_train_steps"):
            require(getattr(self, name) >= 1, name, ">= 1", getattr(self, name))
        for name in ("learning_rate", "clip_eps", "value_coef", "max_grad_norm"):
            require(getattr(self, name) > 0, name, "> 0", getattr(self, name))
        require(0 < self.gamma <= 1, "gamma", "in (0, 1]", self.gamma)
        require(0 <= self.gae_lambda <= 1, "gae_lambda", "in [0, 1]", self.gae_lambda)
        require(self.entropy_coef >= 0, "entropy_coef", ">= 0", self.entropy_coef)
        ceiling = self.max_log_std
        ok = ceiling is None or (isinstance(ceiling, (int, float)) and not isinstance(ceiling, bool)
                                 and math.isfinite(ceiling))
        require(ok, "max_log_std", "a finite number, or None for no ceiling", ceiling)
        ok = all(isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in self.hidden)
        require(ok and len(self.hidden) >= 1, "hidden", "a tuple of ints >= 1", self.hidden)
        require(self.set_width >= 0, "set_width", ">= 0 (0: no set encoder)", self.set_width)
        require(
            self.batch_size % self.num_minibatches == 0,
            "num_minibatches",
            f"a divisor of num_envs * unroll_length = {self.num_envs} * {self.unroll_length} = {self.batch_size}",
            self.num_minibatches,
        )
        require(
            self.total_env_steps >= self.batch_size,
            "total_env_steps",
            f">= num_envs * unroll_length = {self.batch_size} (one train step)",
            self.total_env_steps,
        )


@struct.dataclass
class TrainState:
    """Everything a run carries from one train step to the next (a pytree; batch B = num_envs).

    Attributes:
      params: policy and value variables.
      opt_state: Adam's state.
      obs_stats: running observation statistics ([obs] mean and m2).
      env_state: the batched, auto-resetting env state (arrays [B, ...]).
      episode_return: [B] return so far of each env's current episode.
      key: PRNG key.
      train_steps: [] int32 train steps done.
      env_steps: [] int32 env steps collected.
    """

    params: PPOParams
    opt_state: Any
    obs_stats: RunningStats
    env_state: State
    episode_return: jax.Array
    key: jax.Array
    train_steps: jax.Array
    env_steps: jax.Array


@struct.dataclass
class Transition:
    """One rollout, arrays [T, B, ...].

    obs [T, B, obs] raw observation acted on; action [T, B, act] unclipped Gaussian sample;
    log_prob [T, B] and value [T, B] of the acting policy; next_obs [T, B, obs] the raw
    observation the step led to, before auto-reset (``final_obs``), and next_value [T, B]
    its value; reward, termination,
    truncation [T, B]; episode_return [T, B] the return of the episode that ended at step t
    (meaningful where termination or truncation is 1).
    """

    obs: jax.Array
    action: jax.Array
    log_prob: jax.Array
    value: jax.Array
    next_obs: jax.Array
    next_value: jax.Array
    reward: jax.Array
    termination: jax.Array
    truncation: jax.Array
    episode_return: jax.Array


def make_networks(config: PPOConfig, env: Env) -> PPONetworks:
    """PPO networks for ``env``'s sizes, ``config.hidden`` and, where ``config.set_width``
    > 0, a set encoder for ``env.observation_sets``."""
    if env.num_agents != 1:
        raise ValueError(f"PPO here is single-agent; the env has num_agents={env.num_agents}")
    sets = sets_to_encode(config.set_width, env.observation_sets)
    return make_ppo_networks(env.observation_size, env.action_size, config.hidden, config.init_log_std,
                             sets, config.set_width, config.max_log_std)


def make_optimizer(config: PPOConfig) -> optax.GradientTransformation:
    """Adam after clipping the gradient's global norm to ``max_grad_norm``."""
    return optax.chain(optax.clip_by_global_norm(config.max_grad_norm), optax.adam(config.learning_rate, eps=1e-5))


def policy_params(train_state: TrainState) -> PolicyParams:
    """What ``make_inference_fn(networks)`` needs from a train state."""
    return PolicyParams(obs_stats=train_state.obs_stats, policy=train_state.params.policy)


def init(
    config: PPOConfig,
    env: Env,
    key: jax.Array,
    env_params: Any = None,
    networks: PPONetworks | None = None,
    optimizer: optax.GradientTransformation | None = None,
) -> TrainState:
    """Fresh parameters, optimizer state, env state (``num_envs`` episodes with the env's
    traced ``env_params``, None: its defaults) from ``key``.

    ``networks`` and ``optimizer`` default to ``make_networks`` / ``make_optimizer`` of
    ``config``. With ``normalize_obs`` the statistics start from the first observations.
    """
    networks = make_networks(config, env) if networks is None else networks
    optimizer = make_optimizer(config) if optimizer is None else optimizer
    key, key_params, key_env = jax.random.split(key, 3)
    params = networks.init(key_params)
    env_state = training_env(env, config.num_envs).reset(key_env, env_params)
    obs_stats = init_stats(env.observation_size)
    if config.normalize_obs:
        obs_stats = update_stats(obs_stats, env_state.obs)
    return TrainState(
        params=params,
        opt_state=optimizer.init(params),
        obs_stats=obs_stats,
        env_state=env_state,
        episode_return=jnp.zeros(config.num_envs),
        key=key,
        train_steps=jnp.zeros((), jnp.int32),
        env_steps=jnp.zeros((), jnp.int32),
    )


def _env_step(
    networks: PPONetworks, batched_env: Env, params: PPOParams, obs_stats: RunningStats, carry, key: jax.Array
):
    """One batched step of the acting policy: carry (env_state, episode_return [B])."""
    env_state, episode_return = carry
    obs = normalize(obs_stats, env_state.obs)
    mean, log_std = networks.policy.apply(params.policy, obs)
    action = sample_action(mean, log_std, key)
    next_state = batched_env.step(env_state, jnp.clip(action, -1.0, 1.0))
    next_value = networks.value.apply(params.value, normalize(obs_stats, next_state.info["final_obs"]))
    truncation = next_state.info["truncated"]
    ended_return = episode_return + next_state.reward
    transition = Transition(
        obs=env_state.obs,
        action=action,
        log_prob=gaussian_log_prob(mean, log_std, action),
        value=networks.value.apply(params.value, obs),
        next_obs=next_state.info["final_obs"],
        next_value=next_value,
        reward=next_state.reward,
        termination=next_state.done * (1.0 - truncation),
        truncation=truncation,
        episode_return=ended_return,
    )
    return (next_state, ended_return * (1.0 - next_state.done)), transition


def rollout(config: PPOConfig, env: Env, networks: PPONetworks, train_state: TrainState) -> tuple[TrainState, Transition]:
    """``unroll_length`` steps of all ``num_envs`` envs: the new state and a [T, B] Transition."""
    batched_env = training_env(env, config.num_envs)
    key, key_steps = jax.random.split(train_state.key)
    step = functools.partial(_env_step, networks, batched_env, train_state.params, train_state.obs_stats)
    carry = (train_state.env_state, train_state.episode_return)
    (env_state, episode_return), transitions = jax.lax.scan(
        step, carry, jax.random.split(key_steps, config.unroll_length)
    )
    train_state = train_state.replace(
        env_state=env_state,
        episode_return=episode_return,
        key=key,
        env_steps=train_state.env_steps + config.batch_size,
    )
    return train_state, transitions


def _minibatch_step(config: PPOConfig, networks: PPONetworks, optimizer, carry, minibatch: dict[str, jax.Array]):
    """One Adam step on one minibatch [N / M, ...]: carry (params, opt_state)."""
    params, opt_state = carry
    loss_fn = functools.partial(
        ppo_loss,
        networks=networks,
        batch=minibatch,
        clip_eps=config.clip_eps,
        value_clip=config.value_clip,
        entropy_coef=config.entropy_coef,
        value_coef=config.value_coef,
        normalize_advantages=config.normalize_advantages,
    )
    grads, metrics = jax.grad(loss_fn, has_aux=True)(params)
    updates, opt_state = optimizer.update(grads, opt_state, params)
    metrics = {**metrics, "grad_norm": optax.tree.norm(grads)}
    return (optax.apply_updates(params, updates), opt_state), metrics


def _epoch(config: PPOConfig, networks: PPONetworks, optimizer, make_batch: Callable[[PPOParams], dict],
           carry, key: jax.Array):
    """One pass over ``make_batch(params)`` [N, ...] in ``num_minibatches`` shuffled minibatches."""
    batch = make_batch(carry[0])
    permutation = jax.random.permutation(key, config.batch_size)
    shuffle = lambda x: x[permutation].reshape(config.num_minibatches, -1, *x.shape[1:])  # noqa: E731
    minibatches = jax.tree.map(shuffle, batch)
    step = functools.partial(_minibatch_step, config, networks, optimizer)
    return jax.lax.scan(step, carry, minibatches)


def sgd_batch(
    config: PPOConfig, networks: PPONetworks, obs_stats: RunningStats, transitions: Transition,
    value_params: Any = None,
) -> dict[str, jax.Array]:
    """The [N = T * B, ...] arrays ``ppo_loss`` takes, observations normalised by ``obs_stats``.

    Advantages and returns are GAE of the acting values (``transitions.value`` and
    ``next_value``) or, given ``value_params``, of that value network's values of
    ``obs`` and ``next_obs``. ``value`` stays the acting one (for value clipping).
    """
    values, next_values = transitions.value, transitions.next_value
    if value_params is not None:
        value = lambda obs: networks.value.apply(value_params, normalize(obs_stats, obs))  # noqa: E731
        values, next_values = value(transitions.obs), value(transitions.next_obs)
    advantages, returns = compute_gae(
        transitions.reward, values, next_values, transitions.termination, transitions.truncation,
        config.gamma, config.gae_lambda,
    )
    batch = {
        "obs": normalize(obs_stats, transitions.obs),
        "action": transitions.action,
        "log_prob": transitions.log_prob,
        "value": transitions.value,
        "advantage": advantages,
        "return": returns,
    }
    return jax.tree.map(lambda x: x.reshape(config.batch_size, *x.shape[2:]), batch)


def update(
    config: PPOConfig, networks: PPONetworks, optimizer, train_state: TrainState, transitions: Transition
) -> tuple[TrainState, dict[str, jax.Array]]:
    """GAE on the [T, B] rollout, then ``update_epochs`` x ``num_minibatches`` Adam steps.

    With ``normalize_obs`` the rollout's observations join the statistics after the update,
    so that its observations are normalised as the acting policy saw them and the first
    epoch starts at ratio 1, or before it (``obs_stats_before_update``). The advantages are
    taken once, or at every epoch's start (``recompute_advantages``; ``sgd_batch``).
    Metrics are means over all minibatch steps.
    """
    stats_first = config.normalize_obs and config.obs_stats_before_update
    stats_after = config.normalize_obs and not config.obs_stats_before_update
    obs_stats = update_stats(train_state.obs_stats, transitions.obs) if stats_first else train_state.obs_stats
    batch = functools.partial(sgd_batch, config, networks, obs_stats, transitions)
    if config.recompute_advantages:
        make_batch = lambda params: batch(params.value)  # noqa: E731
    else:
        fixed = batch()
        make_batch = lambda params: fixed  # noqa: E731
    key, key_epochs = jax.random.split(train_state.key)
    epoch = functools.partial(_epoch, config, networks, optimizer, make_batch)
    carry = (train_state.params, train_state.opt_state)
    (params, opt_state), metrics = jax.lax.scan(epoch, carry, jax.random.split(key_epochs, config.update_epochs))
    if stats_after:
        obs_stats = update_stats(obs_stats, transitions.obs)
    train_state = train_state.replace(params=params, opt_state=opt_state, obs_stats=obs_stats, key=key)
    return train_state, jax.tree.map(jnp.mean, metrics)


def episode_metrics(transitions: Transition) -> dict[str, jax.Array]:
    """``returns_sum``: summed returns of the episodes that ended in the rollout;
    ``episodes``: how many ended."""
    ended = jnp.maximum(transitions.termination, transitions.truncation)
    return {"returns_sum": (transitions.episode_return * ended).sum(), "episodes": ended.sum()}


def train_step(
    config: PPOConfig, env: Env, networks: PPONetworks, optimizer
) -> Callable[[TrainState], tuple[TrainState, dict[str, jax.Array]]]:
    """A pure ``step(train_state) -> (train_state, metrics)``: one rollout and one update."""

    def step(train_state: TrainState) -> tuple[TrainState, dict[str, jax.Array]]:
        train_state, transitions = rollout(config, env, networks, train_state)
        train_state, metrics = update(config, networks, optimizer, train_state, transitions)
        train_state = train_state.replace(train_steps=train_state.train_steps + 1)
        return train_state, {**metrics, **episode_metrics(transitions)}

    return step


def _counters(train_state: TrainState) -> dict[str, jax.Array]:
    return {"env_steps": train_state.env_steps, "train_steps": train_state.train_steps}


def deterministic_inference(config: PPOConfig, env: Env) -> Callable[[PolicyParams, jax.Array], jax.Array]:
    """``act(params, obs [..., obs]) -> action [..., act]``: the clipped mean of the policy
    whose ``policy_params`` are ``params``, the observation statistics among them."""
    act = make_inference_fn(make_networks(config, env))
    return lambda params, obs: act(params, obs, jax.random.PRNGKey(0), True)


def deterministic_policy(config: PPOConfig, env: Env, train_state: TrainState) -> Callable[[jax.Array], jax.Array]:
    """``act(obs [..., obs]) -> action [..., act]``: ``deterministic_inference`` of
    ``train_state``'s policy."""
    return functools.partial(deterministic_inference(config, env), policy_params(train_state))


def evaluate_policy(config: PPOConfig, env: Env, train_state: TrainState, key: jax.Array,
                    env_params: Any = None) -> dict[str, jax.Array]:
    """Per-episode totals [eval_episodes] of the deterministic policy on bare ``env``."""
    return chunks.evaluate_actor(env, deterministic_policy(config, env, train_state), config.eval_episodes, key,
                                 env_params)


def make_chunked(config: PPOConfig, env: Env) -> chunks.Chunked:
    """The run in chunks of ``config.chunk_train_steps`` train steps (``chunks.Chunked``).
    Chunk rows: ``chunks.summarise``'s of the update metrics (``loss``, ``policy_loss``,
    ``value_loss``, ``entropy``, ``approx_kl``, ``clip_fraction``, ``grad_norm``), plus
    ``env_steps`` and ``train_steps`` so far."""
    networks = make_networks(config, env)
    optimizer = make_optimizer(config)
    step = train_step(config, env, networks, optimizer)
    return chunks.Chunked(
        init=functools.partial(init, config, env, networks=networks, optimizer=optimizer),
        chunk=chunks.scan_chunk(step, _counters, config.chunk_train_steps),
        make_chunk=lambda n: chunks.scan_chunk(step, _counters, n),
        evaluate=functools.partial(evaluate_policy, config, env),
        num_train_steps=config.num_train_steps, chunk_train_steps=config.chunk_train_steps)


def make_train(
    config: PPOConfig, env: Env, on_progress: chunks.ProgressFn | None = None
) -> Callable[[jax.Array], tuple[TrainState, dict[str, jax.Array]]]:
    """A pure ``train(key) -> (train_state, metrics)`` of ``config.num_train_steps`` steps,
    then ``eval_episodes`` deterministic episodes (see ``chunks.make_train``)."""
    return chunks.make_train(make_chunked(config, env), on_progress)
