"""SAC training: ``init / collect / update / train_step / make_chunked / make_train``.

One *train step* steps all ``num_envs`` envs once (adding ``num_envs`` transitions to the
replay buffer) and then makes ``updates_per_step`` gradient updates (critic, actor,
temperature, Polyak; the critics' targets ``n_step`` steps long, ``n_step.py``), once at
least ``learning_starts`` env steps are in the buffer; before that, actions are uniform in
[-1, 1] (``uniform_warmup``; else the initial policy's own samples, as brax's prefill does).
The policy's exploration noise (the standard normal ``eps`` of ``tanh(mean + std eps)``) is
drawn afresh every step, or, with ``noise_correlation`` rho > 0, follows each env's own AR(1)
process ``eps_t = rho eps_(t-1) + sqrt(1 - rho^2) n_t`` (still N(0, 1) at every step, so the
actor and its log-probs are unchanged; only the behaviour explores in runs of about
1 / (1 - rho) steps, the temporally correlated exploration of Eberhard et al. 2023).
The first ``guide_envs`` envs follow the task's scripted controller (``Env.guide_action``,
with noise) all run, a stream of demonstrations into the buffer that ``bc_weight`` can pull
the actor toward. With ``bc_target="guide"`` the pull is toward the scripted controller's own
action at each buffered state instead of the action taken there, so the states are the
learner's own and the labels a teacher's (kickstarting, Schmitt et al. 2018, on DAgger's
data, Ross et al. 2011); ``bc_decay_env_steps`` fades the pull out, leaving plain SAC.
A *chunk* is ``chunk_train_steps`` train steps in a ``lax.scan``. Both ways of running
share that code (DESIGN.md §2 rule 5):

>>> train = make_train(config, env, on_progress=print)      # the whole run, one program
>>> train_state, metrics = jax.jit(train)(key)               # or jax.vmap(train)(keys)

>>> chunked = make_chunked(config, env)                      # a host loop
>>> train_state = jax.jit(chunked.init)(key); chunk = jax.jit(chunked.chunk, donate_argnums=0)
>>> for _ in range(n): train_state, row = chunk(train_state)  # checkpoint between

Shapes: N = ``num_envs``, B = ``batch_size``.
"""

import dataclasses
import functools
import math
from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax
from flax import struct

from mjx_harvest.agents import chunks
from mjx_harvest.agents.running_stats import RunningStats, init_stats, normalize, update_stats
from mjx_harvest.agents.sac import replay
from mjx_harvest.agents.sac.losses import Transition, actor_loss, alpha_loss, critic_loss, soft_update
from mjx_harvest.agents.sac.n_step import sample_n_step
from mjx_harvest.agents.sac.networks import (
    INIT_LOG_STD, LOG_STD_MAX, LOG_STD_MIN, Params, SACNetworks, make_inference_fn, make_sac_networks)
from mjx_harvest.agents.set_encoder import sets_to_encode
from mjx_harvest.config import TaskConfig, require
from mjx_harvest.env import Env, State
from mjx_harvest.wrappers import training_env

Metrics = dict[str, jax.Array]
BC_TARGETS = ("buffer", "guide")


@dataclasses.dataclass(frozen=True)
class SACConfig(TaskConfig):
    """Static SAC settings. Defaults follow the ball-balance paper where it states them
    (gamma 0.99, Adam 1e-4, batch 128, gradient clip 1, replay 1e6; DESIGN.md §3.3) and the
    SAC paper otherwise (tau 0.005, target entropy -action_size)."""

    num_envs: int = 32  # envs stepped side by side, feeding one buffer
    total_env_steps: int = 1_000_000  # transitions collected over the run (all envs)
    buffer_size: int = 1_000_000  # replay capacity in transitions (n_step > 1: cut to a multiple of num_envs)
    batch_size: int = 128
    learning_rate: float = 1e-4  # Adam, for actor, critics and temperature
    actor_lr_scale: float = 1.0  # the actor's Adam rate is learning_rate times this
    grad_clip_norm: float = 1.0  # global-norm clip of actor and critic gradients
    gamma: float = 0.99
    n_step: int = 1  # steps of the critic's target (agents/sac/n_step.py); 1: one-step SAC
    tau: float = 0.005  # Polyak rate of the target critics
    init_alpha: float = 1.0  # initial temperature
    target_entropy_per_dim: float = -1.0  # the temperature's target entropy [nats] per action dimension
    bc_weight: float = 0.0  # weight of the actor's pull toward bc_target's actions; 0: plain SAC
    bc_target: str = "buffer"  # "buffer": the actions taken (TD3+BC); "guide": the scripted controller's there
    bc_decay_env_steps: int = 0  # 0: bc_weight throughout; else it falls linearly to 0 over these env steps
    updates_per_step: int = 8  # gradient updates per train step (per step of all N envs)
    learning_starts: int = 10_000  # env steps collected before the first update
    uniform_warmup: bool = True  # before learning_starts: uniform actions in [-1, 1]; False: the policy samples
    guide_envs: int = 0  # of the num_envs, these follow the task's scripted controller all run (guide_action)
    guide_noise: float = 0.1  # standard deviation of the Gaussian noise on the guided envs' actions
    noise_correlation: float = 0.0  # AR(1) coefficient of each env's exploration noise from step to step; 0: white
    hidden: tuple[int, ...] = (256, 256)  # actor and critic hidden layer sizes
    init_log_std: float = INIT_LOG_STD  # the untrained actor's log std (-1.5: 0.22 in pre-tanh units)
    set_width: int = 0  # beyond the papers: > 0 encodes the observation's sets of items (agents/set_encoder.py)
    normalize_obs: bool = True  # running mean / std of observations
    reward_scale: float = 1.0  # rewards are multiplied by this in the critic target
    eval_episodes: int = 16  # deterministic-policy episodes evaluated at the end of make_train
    chunk_train_steps: int = 1_000  # train steps per chunk: progress and checkpoint interval

    @property
    def num_train_steps(self) -> int:
        """Train steps in the run: ``total_env_steps // num_envs``."""
        return self.total_env_steps // self.num_envs

    @property
    def replay_capacity(self) -> int:
        """The buffer's slots: ``buffer_size``, cut to a multiple of ``num_envs`` for n-step
        targets, which find an env's next transition ``num_envs`` slots on."""
        return self.buffer_size if self.n_step == 1 else self.buffer_size // self.num_envs * self.num_envs

    @property
    def labels_with_guide(self) -> bool:
        """Whether the buffer keeps the scripted controller's action at each state (the
        behaviour-cloning target, ``bc_target="guide"``)."""
        return self.bc_weight > 0 and self.bc_target == "guide"

    @property
    def uses_guide(self) -> bool:
        """Whether training calls the task's scripted controller (guided envs or its labels)."""
        return self.guide_envs > 0 or self.labels_with_guide

    def bc_weight_at(self, env_steps: jax.Array) -> jax.Array:
        """[] the behaviour-cloning weight after ``env_steps`` collected: ``bc_weight``, or with
        ``bc_decay_env_steps`` > 0 falling linearly from it at ``learning_starts`` to 0."""
        if self.bc_decay_env_steps == 0:
            return jnp.asarray(self.bc_weight, jnp.float32)
        left = 1.0 - (env_steps - self.learning_starts) / self.bc_decay_env_steps
        return self.bc_weight * jnp.clip(left, 0.0, 1.0)

    def check(self) -> None:
        for name in ("num_envs", "batch_size", "n_step", "updates_per_step", "eval_episodes",
                     "chunk_train_steps"):
            require(getattr(self, name) >= 1, name, ">= 1", getattr(self, name))
        for name in ("learning_rate", "actor_lr_scale", "grad_clip_norm", "init_alpha", "reward_scale"):
            require(getattr(self, name) > 0, name, "> 0", getattr(self, name))
        require(0 < self.gamma <= 1, "gamma", "in (0, 1]", self.gamma)
        require(0 < self.tau <= 1, "tau", "in (0, 1]", self.tau)
        require(self.buffer_size >= self.num_envs, "buffer_size",
                f">= num_envs ({self.num_envs})", self.buffer_size)
        require(self.total_env_steps >= self.num_envs, "total_env_steps",
                f">= num_envs ({self.num_envs})", self.total_env_steps)
        require(self.learning_starts >= 0, "learning_starts", ">= 0", self.learning_starts)
        require(0 <= self.guide_envs < self.num_envs, "guide_envs", f"in [0, num_envs) = [0, {self.num_envs})",
                self.guide_envs)
        require(self.guide_noise >= 0, "guide_noise", ">= 0", self.guide_noise)
        require(0 <= self.noise_correlation < 1, "noise_correlation", "in [0, 1)", self.noise_correlation)
        require(self.bc_weight >= 0, "bc_weight", ">= 0", self.bc_weight)
        require(self.bc_target in BC_TARGETS, "bc_target", f"one of {BC_TARGETS}", self.bc_target)
        require(self.bc_decay_env_steps >= 0, "bc_decay_env_steps", ">= 0", self.bc_decay_env_steps)
        require(self.target_entropy_per_dim < math.log(2.0), "target_entropy_per_dim",
                "below log 2 (0.693), a uniform action's entropy", self.target_entropy_per_dim)
        require(LOG_STD_MIN < self.init_log_std < LOG_STD_MAX, "init_log_std",
                f"in ({LOG_STD_MIN}, {LOG_STD_MAX})", self.init_log_std)
        require(len(self.hidden) >= 1 and all(isinstance(h, int) and h >= 1 for h in self.hidden),
                "hidden", "a non-empty sequence of ints >= 1", self.hidden)
        require(self.set_width >= 0, "set_width", ">= 0 (0: no set encoder)", self.set_width)


@struct.dataclass
class TrainState:
    """Everything that changes during training (a pytree; N = num_envs).

    env_state: [N] batched env state; episode_return [N]: return so far of each running
    episode; noise [N, act]: the exploration noise of the last step (at first N(0, 1)); env_steps []:
    transitions collected; update_steps []: gradient updates made.
    """

    actor_params: Params
    critic_params: Params
    target_critic_params: Params
    actor_opt_state: optax.OptState
    critic_opt_state: optax.OptState
    alpha_opt_state: optax.OptState
    log_alpha: jax.Array
    buffer: replay.ReplayBuffer
    obs_stats: RunningStats
    env_state: State
    episode_return: jax.Array
    noise: jax.Array
    key: jax.Array
    env_steps: jax.Array
    update_steps: jax.Array


@dataclasses.dataclass(frozen=True)
class SACSetup:
    """The static pieces the train functions share (built once, on the host)."""

    config: SACConfig
    env: Env  # the batched training env
    guide: Callable[[State], jax.Array]  # batched state [N] -> the scripted controller's actions [N, act]
    networks: SACNetworks
    actor_optimizer: optax.GradientTransformation
    critic_optimizer: optax.GradientTransformation
    alpha_optimizer: optax.GradientTransformation
    target_entropy: float


def _networks(config: SACConfig, env: Env) -> SACNetworks:
    """The actor and critics ``config`` describes, for ``env``'s observation and action sizes
    and, where ``config.set_width`` > 0, its observation's sets."""
    sets = sets_to_encode(config.set_width, env.observation_sets)
    return make_sac_networks(env.observation_size, env.action_size, config.hidden,
                             init_log_std=config.init_log_std, sets=sets, set_width=config.set_width)


def make_setup(config: SACConfig, env: Env) -> SACSetup:
    """Checks ``config`` and builds the training env, networks and optimizers for bare ``env``."""
    config.check()
    if config.uses_guide:  # a task without a scripted controller says so now, not in the chunk's trace
        jax.eval_shape(env.guide_action, jax.eval_shape(env.reset, jax.random.PRNGKey(0)))
    networks = _networks(config, env)

    def clipped_adam(learning_rate: float) -> optax.GradientTransformation:
        return optax.chain(optax.clip_by_global_norm(config.grad_clip_norm), optax.adam(learning_rate))

    return SACSetup(config=config, env=training_env(env, config.num_envs), guide=jax.vmap(env.guide_action),
                    networks=networks,
                    actor_optimizer=clipped_adam(config.learning_rate * config.actor_lr_scale),
                    critic_optimizer=clipped_adam(config.learning_rate),
                    alpha_optimizer=optax.adam(config.learning_rate),
                    target_entropy=config.target_entropy_per_dim * env.action_size)


def _observe(config: SACConfig, obs_stats: RunningStats, obs: jax.Array) -> jax.Array:
    """obs [..., obs] as the networks see it."""
    return normalize(obs_stats, obs) if config.normalize_obs else obs


def init_state(setup: SACSetup, key: jax.Array, env_params: Any = None) -> TrainState:
    """Fresh networks, optimizers, an empty buffer and ``num_envs`` envs reset with the
    env's traced ``env_params`` (None: its defaults)."""
    key, net_key, env_key = jax.random.split(key, 3)
    actor_params, critic_params = setup.networks.init(net_key)
    env_state = setup.env.reset(env_key, env_params)
    obs_size, action_size = setup.networks.obs_size, setup.networks.action_size
    zero = jnp.zeros(())
    example = Transition(obs=jnp.zeros(obs_size), action=jnp.zeros(action_size), reward=zero,
                         next_obs=jnp.zeros(obs_size), terminated=zero, ended=zero,
                         guide_action=jnp.zeros(action_size) if setup.config.labels_with_guide else None)
    log_alpha = jnp.asarray(math.log(setup.config.init_alpha), jnp.float32)
    return TrainState(
        actor_params=actor_params, critic_params=critic_params, target_critic_params=critic_params,
        actor_opt_state=setup.actor_optimizer.init(actor_params),
        critic_opt_state=setup.critic_optimizer.init(critic_params),
        alpha_opt_state=setup.alpha_optimizer.init(log_alpha), log_alpha=log_alpha,
        buffer=replay.init_buffer(setup.config.replay_capacity, example),
        obs_stats=init_stats(obs_size), env_state=env_state,
        episode_return=jnp.zeros(setup.config.num_envs),
        noise=jax.random.normal(jax.random.fold_in(env_key, 1), (setup.config.num_envs, action_size)), key=key,
        env_steps=jnp.zeros((), jnp.int32), update_steps=jnp.zeros((), jnp.int32))


def init(config: SACConfig, env: Env, key: jax.Array) -> TrainState:
    """The train state at step 0 for bare ``env`` (see ``init_state``)."""
    return init_state(make_setup(config, env), key)


def make_transition(obs: jax.Array, action: jax.Array, next_state: State,
                    guide_action: jax.Array | None = None) -> Transition:
    """The transitions [N] from ``obs`` [N, obs] under ``action`` [N, act] to ``next_state``,
    with the scripted controller's actions [N, act] at ``obs`` where given.

    ``next_obs`` is ``info['final_obs']``, the true next observation also where the episode
    ended and AutoReset already started a new one; only ends that are not time-limit
    truncations count as ``terminated``, every end as ``ended``.
    """
    terminated = next_state.done * (1.0 - next_state.info["truncated"])
    return Transition(obs=obs, action=action, reward=next_state.reward,
                      next_obs=next_state.info["final_obs"], terminated=terminated, ended=next_state.done,
                      guide_action=guide_action)


def _guided_rows(config: SACConfig) -> jax.Array:
    """[N] bool: the envs that follow the scripted controller, the first ``guide_envs``."""
    return jnp.arange(config.num_envs) < config.guide_envs


def _guided(config: SACConfig, guide: jax.Array, action: jax.Array, key: jax.Array) -> jax.Array:
    """``action`` [N, act] with its first ``guide_envs`` rows replaced by the scripted
    controller's actions ``guide`` [N, act] plus N(0, ``guide_noise``^2) noise, clipped to [-1, 1]."""
    noise = config.guide_noise * jax.random.normal(key, action.shape)
    guided = jnp.clip(guide + noise, -1.0, 1.0)
    return jnp.where(_guided_rows(config)[:, None], guided, action)


def exploration_noise(rho: float, last: jax.Array, key: jax.Array) -> jax.Array:
    """This step's standard normal noise [N, act]: ``rho last + sqrt(1 - rho^2) n``, with
    ``n ~ N(0, 1)`` drawn from ``key`` (rho = 0: ``n`` itself)."""
    return rho * last + math.sqrt(1.0 - rho**2) * jax.random.normal(key, last.shape, last.dtype)


def collect(setup: SACSetup, ts: TrainState) -> tuple[TrainState, Metrics]:
    """Steps all N envs once and adds the N transitions to the buffer.

    Metrics: ``returns_sum`` (sum of the returns of episodes that ended) and ``episodes``,
    of the envs the policy drives (not the guided ones).
    """
    config = setup.config
    key, act_key, random_key = jax.random.split(ts.key, 3)
    obs = ts.env_state.obs
    noise = exploration_noise(config.noise_correlation, ts.noise, act_key)
    policy_action, _ = setup.networks.sample_with(ts.actor_params, _observe(config, ts.obs_stats, obs), noise)
    action = policy_action
    if config.uniform_warmup:
        random_action = jax.random.uniform(random_key, policy_action.shape, minval=-1.0, maxval=1.0)
        action = jnp.where(ts.env_steps < config.learning_starts, random_action, policy_action)
    guide = setup.guide(ts.env_state) if config.uses_guide else None
    if config.guide_envs:
        action = _guided(config, guide, action, jax.random.fold_in(random_key, 1))
    env_state = setup.env.step(ts.env_state, action)
    episode_return = ts.episode_return + env_state.reward
    ended = env_state.done * ~_guided_rows(config)
    metrics = {"returns_sum": jnp.sum(episode_return * ended), "episodes": jnp.sum(ended)}
    obs_stats = update_stats(ts.obs_stats, obs) if config.normalize_obs else ts.obs_stats
    ts = ts.replace(
        buffer=replay.add(ts.buffer, make_transition(obs, action, env_state,
                                                     guide if config.labels_with_guide else None)),
        obs_stats=obs_stats, env_state=env_state, noise=noise, key=key,
        episode_return=episode_return * (1.0 - env_state.done),
        env_steps=ts.env_steps + config.num_envs)
    return ts, metrics


def _apply_gradients(optimizer: optax.GradientTransformation, grads: Params,
                     opt_state: optax.OptState, params: Params) -> tuple[Params, optax.OptState]:
    updates, opt_state = optimizer.update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state


def update(setup: SACSetup, ts: TrainState) -> tuple[TrainState, Metrics]:
    """One gradient step of the critics, then the actor, then the temperature, then Polyak.

    Samples a batch [B] of ``n_step`` transitions from the buffer, normalised with the
    current observation stats.
    """
    config, networks = setup.config, setup.networks
    key, sample_key, critic_key, actor_key = jax.random.split(ts.key, 4)
    batch, steps = sample_n_step(ts.buffer, sample_key, config.batch_size, config.n_step, config.num_envs,
                                 config.gamma)
    batch = batch.replace(obs=_observe(config, ts.obs_stats, batch.obs),
                          next_obs=_observe(config, ts.obs_stats, batch.next_obs))
    alpha = jnp.exp(ts.log_alpha)

    (_, critic_metrics), grads = jax.value_and_grad(critic_loss, has_aux=True)(
        ts.critic_params, ts.target_critic_params, ts.actor_params, networks, batch, critic_key,
        alpha, config.gamma ** steps, config.reward_scale)
    critic_params, critic_opt_state = _apply_gradients(
        setup.critic_optimizer, grads, ts.critic_opt_state, ts.critic_params)

    (_, actor_metrics), grads = jax.value_and_grad(actor_loss, has_aux=True)(
        ts.actor_params, critic_params, networks, batch.obs, actor_key, alpha,
        batch.guide_action if config.labels_with_guide else batch.action, config.bc_weight_at(ts.env_steps))
    actor_params, actor_opt_state = _apply_gradients(
        setup.actor_optimizer, grads, ts.actor_opt_state, ts.actor_params)

    (_, alpha_metrics), grads = jax.value_and_grad(alpha_loss, has_aux=True)(
        ts.log_alpha, actor_metrics["log_prob"], setup.target_entropy)
    log_alpha, alpha_opt_state = _apply_gradients(
        setup.alpha_optimizer, grads, ts.alpha_opt_state, ts.log_alpha)

    ts = ts.replace(
        actor_params=actor_params, critic_params=critic_params,
        target_critic_params=soft_update(ts.target_critic_params, critic_params, config.tau),
        actor_opt_state=actor_opt_state, critic_opt_state=critic_opt_state,
        alpha_opt_state=alpha_opt_state, log_alpha=log_alpha, key=key,
        update_steps=ts.update_steps + 1)
    return ts, {**critic_metrics, **actor_metrics, **alpha_metrics}


def _update_many(setup: SACSetup, ts: TrainState) -> tuple[TrainState, Metrics]:
    """``updates_per_step`` updates in a scan; metrics averaged, with ``updated`` = 1."""
    ts, metrics = jax.lax.scan(lambda s, _: update(setup, s), ts, None, setup.config.updates_per_step)
    return ts, {**jax.tree.map(jnp.mean, metrics), "updated": jnp.ones(())}


def _skip_updates(setup: SACSetup, ts: TrainState) -> tuple[TrainState, Metrics]:
    """No update (still filling the buffer): zero metrics shaped like ``_update_many``'s."""
    shapes = jax.eval_shape(functools.partial(_update_many, setup), ts)[1]
    return ts, jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)


def train_step(setup: SACSetup) -> Callable[[TrainState], tuple[TrainState, Metrics]]:
    """``step(train_state) -> (train_state, metrics)``: collect, then updates once
    ``env_steps >= learning_starts``."""

    def step(ts: TrainState) -> tuple[TrainState, Metrics]:
        ts, collect_metrics = collect(setup, ts)
        ready = ts.env_steps >= setup.config.learning_starts
        ts, update_metrics = jax.lax.cond(ready, functools.partial(_update_many, setup),
                                          functools.partial(_skip_updates, setup), ts)
        return ts, {**collect_metrics, **update_metrics}

    return step


def _counters(ts: TrainState) -> Metrics:
    return {"env_steps": ts.env_steps, "update_steps": ts.update_steps}


def policy_params(config: SACConfig, ts: TrainState) -> tuple[RunningStats | None, Any]:
    """What ``deterministic_inference`` needs from a train state: ``(obs_stats or None where
    observations are not normalised, actor_params)``."""
    return (ts.obs_stats if config.normalize_obs else None, ts.actor_params)


def deterministic_inference(config: SACConfig, env: Env) -> Callable[[Any, jax.Array], jax.Array]:
    """``act(params, obs [..., obs]) -> action [..., act]``: ``tanh(mean)`` of the actor whose
    ``policy_params`` are ``params``, the observation statistics among them."""
    inference = make_inference_fn(_networks(config, env))
    return lambda params, obs: inference(params, obs, jax.random.PRNGKey(0), True)


def deterministic_policy(config: SACConfig, env: Env, ts: TrainState) -> Callable[[jax.Array], jax.Array]:
    """``act(obs [..., obs]) -> action [..., act]``: ``deterministic_inference`` of ``ts``'s
    actor."""
    return functools.partial(deterministic_inference(config, env), policy_params(config, ts))


def evaluate_policy(config: SACConfig, env: Env, ts: TrainState, key: jax.Array,
                    env_params: Any = None) -> dict[str, jax.Array]:
    """Per-episode totals [eval_episodes] of the deterministic policy on bare ``env``."""
    return chunks.evaluate_actor(env, deterministic_policy(config, env, ts), config.eval_episodes, key, env_params)


def make_chunked(config: SACConfig, env: Env) -> chunks.Chunked:
    """The run in chunks of ``config.chunk_train_steps`` train steps (``chunks.Chunked``);
    ``env`` is the bare task (no wrappers). Chunk rows: ``chunks.summarise``'s of the SAC
    losses, plus ``env_steps`` and ``update_steps`` so far."""
    setup = make_setup(config, env)
    step = train_step(setup)
    return chunks.Chunked(
        init=functools.partial(init_state, setup),
        chunk=chunks.scan_chunk(step, _counters, config.chunk_train_steps),
        make_chunk=lambda n: chunks.scan_chunk(step, _counters, n),
        evaluate=functools.partial(evaluate_policy, config, env),
        num_train_steps=config.num_train_steps, chunk_train_steps=config.chunk_train_steps)


def make_train(config: SACConfig, env: Env, on_progress: chunks.ProgressFn | None = None
               ) -> Callable[[jax.Array], tuple[TrainState, Metrics]]:
    """A pure ``train(key) -> (train_state, metrics)`` running the whole run, then
    ``eval_episodes`` deterministic episodes (see ``chunks.make_train``)."""
    return chunks.make_train(make_chunked(config, env), on_progress)
