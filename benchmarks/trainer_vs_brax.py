"""Our SAC and PPO against brax's own trainers on the same task (issue 3 item 7).

    python benchmarks/trainer_vs_brax.py                          # harvest, sac and ppo, presets
    python benchmarks/trainer_vs_brax.py --algos sac --sweep "sac:" "sac:learning_rate=1e-3"

For each algorithm both trainers run in this process, one after the other, with the same
number of envs, the same learner settings (the platform's preset from
``mjx_harvest.train_presets`` plus a sweep entry's overrides; for brax translated to its
argument names, ``brax_settings``), the same evaluation interval (``--eval-every-env-steps``)
and the same number of deterministic evaluation episodes:

- ours: the learner with a chunk of one evaluation interval, its programs compiled ahead of
  time side by side by ``mjx-harvest train``'s ``trainer.compile_run`` (one seed); after
  each chunk the compiled evaluation plays the deterministic policy.
- brax: ``brax.training.agents.<algo>.train.train`` on ``brax_adapter.BraxAdapter(env)``,
  ``num_evals`` set so that one epoch is one evaluation interval, ``deterministic_eval``
  on; its ``progress_fn`` records each evaluation. Two of brax's own choices can be set to
  ours (``BraxOptions``): ``--brax-start ours`` gives brax's PPO our initial policy (a
  Gaussian with a state-independent log std of ``init_log_std`` and a mean layer scaled
  as ours, where brax's own is a tanh-Gaussian of state-dependent spread about 0.69 around
  a random mean), and ``--brax-resets fresh`` restarts each of its training envs from a
  new episode where brax's ``AutoResetWrapper`` replays the env's first one
  (``brax_adapter.wrap_fresh_episodes``).

A run stops at the first evaluation that reaches the target (``--target-metric`` >=
``--target-threshold``, the metric being the mean over the evaluation episodes of the
episode's summed metric: harvest's ``success`` >= 0.98 is a success rate of 98%, Table I's
OSC+RL), when the next interval, as long as the last (from the evaluation before, brax's
untrained one included), would end past ``--budget-s``, or at ``total_env_steps``. The
first trained interval holds the compilation (brax's and, from the run's start, ours), so
it predicts nothing: one more interval follows it unless it ended past the budget.

Measured per run:
- ``time_to_target_s``: wall clock from the run's start, before anything is compiled, to
  the end of the evaluation that reached the target: compilation and evaluations included.
- ``env_steps_per_s``: training throughput, evaluation excluded: the env steps between the
  first evaluation past warm-up and the last one over the training time between them (ours:
  the timed chunks; brax: its ``training/walltime``, the timed epochs). Warm-up is the
  first interval (brax compiles in it; ours compiled before it) and SAC's random-action
  prefill (``learning_starts``); null with fewer than two evaluations after it.

The JSON is written after every evaluation, the run in progress included (``stopped``:
``running``), so a call cut short keeps the curves so far; one stopped by Ctrl-C or
``timeout -s INT`` marks its run ``interrupted``, prints the table and exits 130. Per algorithm it holds each trainer's best run (the
first to reach the target, else the best value); ``sweep`` holds every run with its curve.
A run of other algorithms into the same ``--out`` keeps the algorithms it did not measure,
each with the provenance of the call that did (its ``measured``).
"""

import dataclasses
import functools
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Callable, Literal, NamedTuple

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling modules: benchmarks/ is no package

import mjx_harvest  # noqa: E402  (sets the XLA flags before jax starts)
import jax  # noqa: E402
import numpy as np  # noqa: E402
import tyro  # noqa: E402
from brax.training.agents.ppo import networks as brax_ppo_networks  # noqa: E402
from brax.training.agents.ppo import train as brax_ppo  # noqa: E402
from brax.training.agents.sac import networks as brax_sac_networks  # noqa: E402
from brax.training.agents.sac import train as brax_sac  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

import brax_compat  # noqa: E402
from brax_adapter import BraxAdapter, wrap_fresh_episodes  # noqa: E402
from mjx_harvest import train_presets  # noqa: E402
from mjx_harvest.agents.mlp import final_layer_init  # noqa: E402
from mjx_harvest.agents.ppo.networks import MEAN_INIT_SCALE  # noqa: E402
from mjx_harvest.algorithms import get_algorithm  # noqa: E402
from mjx_harvest.env import Env  # noqa: E402
from mjx_harvest.overrides import parse_overrides  # noqa: E402
from mjx_harvest.provenance import provenance, write_json  # noqa: E402
from mjx_harvest.run_dir import RunSpec  # noqa: E402
from mjx_harvest.trainer import compile_run, eval_keys, seed_keys  # noqa: E402

ALGOS = ("sac", "ppo")
TRAINERS = ("ours", "brax")


@dataclasses.dataclass(frozen=True)
class Target:
    """Reached when the mean over evaluation episodes of the episode's summed ``metric``
    (one of ``make_evaluate``'s totals: ``score`` is the return) is >= ``threshold``."""

    metric: str
    threshold: float

    def of_ours(self, totals: dict[str, np.ndarray]) -> float:
        """The value from ``make_evaluate``'s per-episode totals ([seeds, episodes] or [episodes])."""
        return float(np.mean(totals[self.metric]))

    def of_brax(self, metrics: dict[str, Any]) -> float:
        """The value from brax's evaluator metrics (``eval/episode_reward`` is the return)."""
        return float(metrics[f"eval/episode_{'reward' if self.metric == 'score' else self.metric}"])


@dataclasses.dataclass
class Run:
    """One trainer's run: its evaluations (the learning curve) and how it ended.

    Curve points: ``wall_s`` since the run's start, ``env_steps``, ``train_s`` (training
    time so far, evaluations excluded; None for brax's evaluation before training) and the
    target metric's ``value``. ``on_record(run)`` is called after each evaluation.
    """

    trainer: str
    algo: str
    overrides: dict
    config: dict
    target: Target
    budget_s: float
    warmup_env_steps: int
    brax_settings: dict | None = None
    curve: list[dict] = dataclasses.field(default_factory=list)
    stopped: str = "running"
    on_record: Callable[["Run"], None] = dataclasses.field(default=lambda run: None, repr=False, compare=False)

    def record(self, wall_s: float, env_steps: int, train_s: float | None, value: float) -> bool:
        """Adds an evaluation; True when the run should stop: the target is reached, or the
        next interval (as long as the last, none after the compiling first) would end past
        the budget."""
        self.curve.append({"wall_s": wall_s, "env_steps": env_steps, "train_s": train_s, "value": value})
        if value >= self.target.threshold:
            self.stopped = "target"
        elif wall_s + self._next_interval_s() > self.budget_s:
            self.stopped = "budget"
        self.on_record(self)
        return self.stopped != "running"

    def finish(self) -> "Run":
        """Marks a run that neither the target nor the budget stopped as ended at ``total_env_steps``."""
        if self.stopped == "running":
            self.stopped = "total_env_steps"
        return self

    def _trained(self) -> list[dict]:
        return [p for p in self.curve if p["train_s"] is not None]

    def _next_interval_s(self) -> float:
        """The next interval's predicted seconds: those between the last two trained
        evaluations; 0 before there are two, the first trained interval holding the
        compilation."""
        if len(self._trained()) < 2:
            return 0.0
        return self.curve[-1]["wall_s"] - self.curve[-2]["wall_s"]

    @property
    def time_to_target_s(self) -> float | None:
        return next((p["wall_s"] for p in self.curve if p["value"] >= self.target.threshold), None)

    @property
    def best_value(self) -> float:
        values = [p["value"] for p in self.curve if not math.isnan(p["value"])]
        return max(values) if values else math.nan

    @property
    def env_steps_per_s(self) -> float | None:
        trained = self._trained()
        base = next((p for p in trained if p["env_steps"] >= self.warmup_env_steps), None)
        if base is None or base is trained[-1]:
            return None
        return (trained[-1]["env_steps"] - base["env_steps"]) / (trained[-1]["train_s"] - base["train_s"])

    def to_json(self) -> dict:
        return {"trainer": self.trainer, "overrides": self.overrides, "config": self.config,
                "brax_settings": self.brax_settings, "stopped": self.stopped,
                "time_to_target_s": self.time_to_target_s, f"best_{self.target.metric}": self.best_value,
                "env_steps_per_s": self.env_steps_per_s, "curve": self.curve}


@dataclasses.dataclass(frozen=True)
class BraxOptions:
    """Where brax's trainer follows its own design or ours, beyond the mapped learner settings.

    ``start``: PPO's initial policy, brax's own (``brax``) or ours (``ours``, PPO only).
    ``resets``: a training env whose episode ended restarts from its ``first_state`` (brax's
    ``AutoResetWrapper``) or from a ``fresh`` episode, as ours do.
    """

    start: Literal["brax", "ours"] = "brax"
    resets: Literal["first_state", "fresh"] = "first_state"


def brax_sac_settings(config, options: BraxOptions) -> dict:
    """brax SAC's ``train`` arguments for our ``SACConfig`` (not mapped: gradient clipping,
    the initial temperature, which brax fixes at 1, ``n_step``: brax's targets are
    one-step, ``noise_correlation``: brax explores with white noise, and the initial
    policy: brax's SAC networks take no initialisation of the mean layer)."""
    if options.start != "brax":
        raise SystemExit("--brax-start ours maps PPO's initial policy only; brax's SAC starts with its own")
    return dict(num_envs=config.num_envs, num_timesteps=config.total_env_steps, learning_rate=config.learning_rate,
                discounting=config.gamma, tau=config.tau, batch_size=config.batch_size,
                grad_updates_per_step=config.updates_per_step, min_replay_size=config.learning_starts,
                max_replay_size=config.buffer_size, normalize_observations=config.normalize_obs,
                reward_scaling=config.reward_scale, network={"hidden_layer_sizes": tuple(config.hidden)},
                episode_resets=options.resets)


def brax_ppo_start(config, options: BraxOptions) -> dict:
    """brax PPO's network arguments for the initial policy ``options.start`` names: {} for
    brax's own; for ours, a Gaussian (actions clipped by the env, as ours are) with a
    state-independent std of exp(``init_log_std``) and the mean's last layer initialised at
    our scale (``mean_init_scale``, turned into brax's initialiser by ``brax_network_kwargs``)."""
    if options.start == "brax":
        return {}
    return {"distribution_type": "normal", "noise_std_type": "log", "init_noise_std": math.exp(config.init_log_std),
            "mean_init_scale": MEAN_INIT_SCALE}


def brax_network_kwargs(network: dict) -> dict:
    """``network`` (JSON-friendly, as recorded) as brax's network factory's arguments:
    ``mean_init_scale`` becomes the mean layer's initialiser, our ``MLP``'s last layer's."""
    kwargs = {k: v for k, v in network.items() if k != "mean_init_scale"}
    if "mean_init_scale" in network:
        kwargs.update(mean_kernel_init_fn=final_layer_init,
                      mean_kernel_init_kwargs={"scale": network["mean_init_scale"]})
    return kwargs


def brax_ppo_settings(config, options: BraxOptions) -> dict:
    """brax PPO's ``train`` arguments for our ``PPOConfig``: a train step of ``num_envs *
    unroll_length`` env steps in ``num_minibatches`` minibatches (brax's ``batch_size`` is
    envs per minibatch) over ``update_epochs`` epochs, the initial policy as
    ``brax_ppo_start`` says (not mapped: value clipping; ``max_log_std``, which brax has no
    ceiling for; ``obs_stats_before_update`` and
    ``recompute_advantages``: brax always adds a rollout to its statistics before the update
    and takes the advantages with the current value network at every minibatch)."""
    if config.num_envs % config.num_minibatches:
        raise ValueError(f"brax PPO needs num_envs ({config.num_envs}) divisible by num_minibatches "
                         f"({config.num_minibatches})")
    return dict(num_envs=config.num_envs, num_timesteps=config.total_env_steps, learning_rate=config.learning_rate,
                discounting=config.gamma, gae_lambda=config.gae_lambda, clipping_epsilon=config.clip_eps,
                entropy_cost=config.entropy_coef, vf_loss_coefficient=config.value_coef,
                max_grad_norm=config.max_grad_norm, normalize_advantage=config.normalize_advantages,
                normalize_observations=config.normalize_obs, unroll_length=config.unroll_length,
                batch_size=config.num_envs // config.num_minibatches, num_minibatches=config.num_minibatches,
                num_updates_per_batch=config.update_epochs,
                network={"policy_hidden_layer_sizes": tuple(config.hidden),
                         "value_hidden_layer_sizes": tuple(config.hidden), **brax_ppo_start(config, options)},
                episode_resets=options.resets)


class Bridge(NamedTuple):
    """What the benchmark needs to know of one algorithm, ours and brax's."""

    train_step_env_steps: Callable[[Any], int]  # env steps of one of our train steps
    warmup_env_steps: Callable[[Any], int]  # random-action env steps before learning
    brax_settings: Callable[[Any, BraxOptions], dict]
    brax_train: Callable[..., Any]
    brax_networks: Callable[..., Any]


BRIDGES = {
    "sac": Bridge(lambda c: c.num_envs, lambda c: c.learning_starts, brax_sac_settings, brax_sac.train,
                  brax_sac_networks.make_sac_networks),
    "ppo": Bridge(lambda c: c.batch_size, lambda c: 0, brax_ppo_settings, brax_ppo.train,
                  brax_ppo_networks.make_ppo_networks),
}


def run_ours(spec: RunSpec, run: Run) -> Run:
    """Our trainer as ``mjx-harvest train`` runs it (``trainer.compile_run``: the programs
    compiled ahead of time, side by side): chunks of train steps, each followed by an
    evaluation of the deterministic policy, until ``run`` stops."""
    start = time.perf_counter()
    compiled = compile_run(spec)
    state = compiled.init(seed_keys(spec))
    train_s = 0.0
    for chunk in range(len(compiled.lengths)):
        last = chunk == len(compiled.lengths) - 1
        chunk_start = time.perf_counter()
        state, row = (compiled.rest_chunk if last and compiled.rest_chunk else compiled.chunk)(state)
        env_steps = int(row["env_steps"][0])  # waits for the chunk
        train_s += time.perf_counter() - chunk_start
        value = run.target.of_ours(jax.device_get(compiled.evaluate(state, eval_keys(spec))))
        if run.record(time.perf_counter() - start, env_steps, train_s, value):
            break
    return run


class _Stop(Exception):
    """Raised from brax's ``progress_fn`` to end its training at the target or budget."""


def brax_num_evals(algo: str, config) -> int:
    """brax's ``num_evals`` for epochs as long as our chunks (plus its evaluation at step 0)."""
    bridge = BRIDGES[algo]
    chunk_env_steps = config.chunk_train_steps * bridge.train_step_env_steps(config)
    prefill = bridge.warmup_env_steps(config)  # brax SAC fills its buffer before the first epoch
    return 1 + max(1, round((config.total_env_steps - prefill) / chunk_env_steps))


def train_brax(env: Env, algo: str, config, progress_fn: Callable[[int, dict], None], seed: int,
               options: BraxOptions) -> None:
    """brax's trainer of ``algo`` on ``BraxAdapter(env)`` with ``config`` translated
    (``Bridge.brax_settings``, ``options`` applied), evaluating ``config.eval_episodes``
    deterministic episodes after every epoch of one chunk's env steps and reporting to
    ``progress_fn(env_steps, metrics)``."""
    bridge = BRIDGES[algo]
    settings = bridge.brax_settings(config, options)
    network = brax_network_kwargs(settings.pop("network"))
    wrap_env_fn = wrap_fresh_episodes if settings.pop("episode_resets") == "fresh" else None
    adapter = BraxAdapter(env)
    bridge.brax_train(environment=adapter, episode_length=adapter.episode_length,
                      num_evals=brax_num_evals(algo, config), num_eval_envs=config.eval_episodes,
                      deterministic_eval=True, seed=seed, progress_fn=progress_fn, wrap_env_fn=wrap_env_fn,
                      network_factory=functools.partial(bridge.brax_networks, **network), **settings)


def run_brax(env: Env, algo: str, run: Run, config, seed: int, options: BraxOptions) -> Run:
    """brax's trainer (``train_brax``), stopped from its ``progress_fn`` as ``run`` says."""
    start = time.perf_counter()

    def progress(env_steps: int, metrics: dict) -> None:
        train_s = metrics.get("training/walltime")  # absent at brax's evaluation before training
        if run.record(time.perf_counter() - start, int(env_steps), train_s, run.target.of_brax(metrics)):
            raise _Stop

    try:
        train_brax(env, algo, config, progress, seed, options)
    except _Stop:
        pass
    return run


def sweep_overrides(sweep: tuple[str, ...], algos: tuple[str, ...]) -> dict[str, list[dict]]:
    """Per algorithm in ``algos``, the learner overrides of each setting ("sac:lr=1e-3
    batch_size=256"; "sac:" is the preset alone, the default where an algorithm has none)."""
    found = {algo: [] for algo in algos}
    for entry in sweep:
        algo, sep, rest = entry.partition(":")
        if not sep or algo not in ALGOS:
            raise SystemExit(f"--sweep entry {entry!r} must be ALGO:key=value ... with ALGO one of {ALGOS}")
        if algo in found:
            found[algo].append(parse_overrides(tuple(rest.split())))
    return {algo: entries or [{}] for algo, entries in found.items()}


def learner_config(task: str, algo: str, overrides: dict, eval_every_env_steps: int):
    """The preset with ``overrides``, its chunk one evaluation interval long (at least one
    train step, at most the run)."""
    config = get_algorithm(algo).config_class().validated(**{**train_presets.preset(task, algo), **overrides})
    per_step = BRIDGES[algo].train_step_env_steps(config)
    return config.validated(chunk_train_steps=min(max(1, eval_every_env_steps // per_step), config.num_train_steps))


def new_run(spec: RunSpec, trainer: str, overrides: dict, target: Target, budget_s: float,
            on_record: Callable[[Run], None], options: BraxOptions) -> Run:
    """The not yet started ``Run`` of ``trainer`` with ``spec``'s learner config (and, for
    brax, ``options``)."""
    algo, config = spec.algo, spec.algo_config
    bridge = BRIDGES[algo]
    return Run(trainer=trainer, algo=algo, overrides=overrides, config=dataclasses.asdict(config), target=target,
               budget_s=budget_s, warmup_env_steps=bridge.warmup_env_steps(config),
               brax_settings=bridge.brax_settings(config, options) if trainer == "brax" else None,
               on_record=on_record)


def measure(env: Env, spec: RunSpec, run: Run, options: BraxOptions) -> Run:
    """Trains ``run``'s trainer with ``spec``'s learner config on ``env`` (``spec``'s task;
    brax with ``options``)."""
    if run.trainer == "ours":
        return run_ours(spec, run).finish()
    return run_brax(env, spec.algo, run, spec.algo_config, spec.seed, options).finish()


def best_run(runs: list[Run]) -> Run:
    """The first to reach the target, else the one with the best value."""
    reached = [r for r in runs if r.time_to_target_s is not None]
    if reached:
        return min(reached, key=lambda r: r.time_to_target_s)
    return max(runs, key=lambda r: -math.inf if math.isnan(r.best_value) else r.best_value)


def algo_summary(runs: list[Run], target: Target) -> dict:
    """The issue's per-algorithm entry: each trainer's best run (brax's with the settings it
    was given), and a note where one did not reach the target."""
    summary, notes = {}, []
    for trainer in TRAINERS:
        mine = [r for r in runs if r.trainer == trainer]
        if not mine:
            continue
        best = best_run(mine)
        summary.update({f"{trainer}_env_steps_per_s": best.env_steps_per_s,
                        f"{trainer}_time_to_target_s": best.time_to_target_s,
                        f"{trainer}_best_{target.metric}": best.best_value,
                        f"{trainer}_overrides": best.overrides})
        if trainer == "brax":
            summary["brax_settings"] = best.brax_settings  # its translation of ours and BraxOptions
        if best.time_to_target_s is None:
            notes.append(f"{trainer} did not reach {target.metric} >= {target.threshold} in any of its "
                         f"{len(mine)} run(s) (budget {best.budget_s:g} s); its best was {best.best_value:.3f}")
    summary["num_envs"] = runs[0].config["num_envs"]
    summary["note"] = "; ".join(notes) or "both reached the target"
    return summary


def results(call: dict, header: dict, runs: list[Run], target: Target) -> dict:
    """The JSON: ``call``'s provenance (taken at the call's start, so a commit made while it
    runs is not recorded as its code), ``header``, an ``algo_summary`` per algorithm run so far and
    every run under ``sweep``. Each summary also holds the call that measured it under
    ``measured`` (provenance, budget, evaluation interval), which a later call for other
    algorithms into the same file keeps while it rewrites the top level."""
    measured = {**call, "budget_s": header["budget_s"], "eval_every_env_steps": header["eval_every_env_steps"]}
    by_algo = {algo: [r for r in runs if r.algo == algo] for algo in ALGOS if any(r.algo == algo for r in runs)}
    return {**call, **header,
            **{algo: {**algo_summary(rs, target), "measured": measured} for algo, rs in by_algo.items()},
            "sweep": {algo: [r.to_json() for r in rs] for algo, rs in by_algo.items()}}


def merged_with_earlier(out: Path, payload: dict) -> dict:
    """``payload`` plus the algorithms that an earlier run of the same task and target in
    ``out`` measured and this one did not."""
    if not out.exists():
        return payload
    earlier = json.loads(out.read_text())
    if (earlier.get("task"), earlier.get("target")) != (payload["task"], payload["target"]):
        return payload
    kept = [a for a in ALGOS if a in earlier and a not in payload]
    return {**payload, **{a: earlier[a] for a in kept},
            "sweep": {**{a: earlier["sweep"][a] for a in kept}, **payload["sweep"]}}


def print_table(console: Console, runs: list[Run], title: str) -> None:
    """One row per run; ``setting`` numbers the sweep entries of an algorithm from 1."""
    table = Table(title=title)
    for col in ("algo", "setting", "trainer", "stopped at", "time to target s", "best", "env steps/s"):
        table.add_column(col, justify="right")
    numbers: dict[tuple[str, str], int] = {}
    for r in runs:
        key = (r.algo, repr(r.overrides))
        if key not in numbers:
            numbers[key] = 1 + sum(algo == r.algo for algo, _ in numbers)
        number = numbers[key]
        ttt, sps = r.time_to_target_s, r.env_steps_per_s
        table.add_row(r.algo, str(number), r.trainer, r.stopped, "-" if ttt is None else f"{ttt:.1f}",
                      f"{r.best_value:.3f}", "-" if sps is None else f"{sps:,.0f}")
    console.print(table)


def main(task: str = "harvest", algos: tuple[Literal["sac", "ppo"], ...] = ALGOS,
         trainers: tuple[Literal["ours", "brax"], ...] = TRAINERS, num_envs: int | None = None,
         budget_s: float = 90.0, sweep: tuple[str, ...] = (), eval_every_env_steps: int = 20_480,
         eval_episodes: int | None = None, target_metric: str = "success", target_threshold: float = 0.98,
         task_override: tuple[str, ...] = (), seed: int = 0, brax_start: Literal["brax", "ours"] = "brax",
         brax_resets: Literal["first_state", "fresh"] = "first_state",
         out: Path = Path("benchmarks/results/trainer_vs_brax.json")) -> None:
    """Runs ours and brax's trainer for every algorithm and sweep setting; writes ``out``.

    Args:
      task: registered task name.
      algos: the algorithms to compare.
      trainers: the trainers of each setting, in the order they run (brax first secures its
        measurement where a GPU call may end early).
      num_envs: envs of every run (default: each algorithm's preset).
      budget_s: wall-clock budget of each run, compilation included.
      sweep: settings to run, each ALGO:key=value ... of learner config overrides on the
        preset ("sac:" the preset itself); an algorithm without an entry runs its preset.
      eval_every_env_steps: env steps between evaluations (rounded down to whole train steps).
      eval_episodes: deterministic evaluation episodes (default: the preset's).
      target_metric: the per-episode total whose mean over the episodes must reach the
        threshold (score: the return; harvest: success, so the mean is the success rate).
      target_threshold: the target's threshold.
      task_override: task config overrides as key=value (e.g. control_dt_s=0.1 for a quick test).
      seed: PRNG seed of every run.
      brax_start: brax PPO's initial policy: brax's own, or ours (``BraxOptions``).
      brax_resets: brax's training envs restart from their first episode (brax's way) or a
        fresh one (ours).
      out: the results JSON.
    """
    brax_compat.install()
    console = Console()
    task_overrides = parse_overrides(task_override)
    env = mjx_harvest.make(task, **task_overrides)
    metrics = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).metrics
    if target_metric not in ("score", *metrics):
        raise SystemExit(f"--target-metric must be score or one of {task}'s metrics {sorted(metrics)}, "
                         f"got {target_metric!r}")
    target = Target(target_metric, target_threshold)
    options = BraxOptions(brax_start, brax_resets)
    fixed = {k: v for k, v in (("num_envs", num_envs), ("eval_episodes", eval_episodes)) if v is not None}
    header = {"task": task, "task_overrides": task_overrides, "target": dataclasses.asdict(target),
              "budget_s": budget_s, "eval_every_env_steps": eval_every_env_steps}
    runs: list[Run] = []
    call = provenance()

    def write() -> None:
        write_json(out, merged_with_earlier(out, results(call, header, runs, target)))

    def show_and_write(run: Run) -> None:
        """Shows ``run``'s latest evaluation and writes the JSON with every run so far."""
        point = run.curve[-1]
        console.print(f"{run.algo} {run.trainer}: {point['wall_s']:.0f} s, {point['env_steps']:,} env steps, "
                      f"{target.metric} {point['value']:.3f}")
        write()

    try:
        for algo, settings in sweep_overrides(sweep, algos).items():
            for overrides in settings:
                config = learner_config(task, algo, {**overrides, **fixed}, eval_every_env_steps)
                spec = RunSpec(task=task, task_config=env.config, algo=algo, algo_config=config, seeds=1, seed=seed)
                for trainer in trainers:
                    runs.append(new_run(spec, trainer, overrides, target, budget_s, show_and_write, options))
                    measure(env, spec, runs[-1], options)
                    console.print(f"{algo} {trainer} {overrides or 'preset'}: stopped at {runs[-1].stopped}, best "
                                  f"{runs[-1].best_value:.3f}, time to target {runs[-1].time_to_target_s}, "
                                  f"env steps/s {runs[-1].env_steps_per_s}")
                    write()
    except KeyboardInterrupt:
        if runs and runs[-1].stopped == "running":
            runs[-1].stopped = "interrupted"
            write()
        print_table(console, runs, f"{task}: ours vs brax, interrupted ({call['device']})")
        console.print(f"interrupted; {out} holds the evaluations so far")
        raise SystemExit(130)
    print_table(console, runs, f"{task}: ours vs brax ({call['device']})")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    tyro.cli(main)
