"""The ``mjx-harvest`` command line (also ``python -m mjx_harvest``).

    mjx-harvest train harvest --algo sac --seeds 2 --out runs/harvest_sac
    mjx-harvest train --resume runs/harvest_sac
    mjx-harvest export runs/harvest_sac
    mjx-harvest eval harvest --policy osc gravity osc_rl=runs/harvest_sac --episodes 1000
    mjx-harvest trace ball_balance --policy pd_clear sac=runs/ball_balance_sac --seconds 4
"""

import functools
import math
import sys
import time
from pathlib import Path
from typing import Annotated, Literal, NamedTuple

import jax
import tyro
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from mjx_harvest import registry, train_presets
from mjx_harvest.checkpoints import CheckpointError
from mjx_harvest.compile_cache import DEFAULT_CACHE_DIR, enable_compile_cache
from mjx_harvest.env import Env
from mjx_harvest.envs import ball_balance_table, harvest_table
from mjx_harvest.episode_trace import episode_ends, make_trace, plot_trace
from mjx_harvest.evaluate import make_segments
from mjx_harvest.export import policy_info
from mjx_harvest.nudge import Nudge, NudgeDims, make_nudge, no_nudge, nudgeable
from mjx_harvest.overrides import parse_overrides
from mjx_harvest.policies import EvalPolicy, resolve
from mjx_harvest.run_dir import RunDir, RunSpec
from mjx_harvest.trainer import TrainingDiverged, compile_run, export_run, plot_curves, train_run

console = Console()

# Options that take several values after one flag (tuple fields of the subcommands).
MULTI_VALUE_FLAGS = ("--config", "--override", "--policy", "--metrics")

# Per task: the table ``eval`` prints and writes to runs/eval/TASK_table.json (or --out).
TASK_TABLES = {"harvest": harvest_table.TABLE, "ball_balance": ball_balance_table.TABLE}


def evaluate(
    task: Annotated[str, tyro.conf.Positional],
    policy: tuple[str, ...] = ("osc",),
    episodes: int = 64,
    seed: int = 0,
    override: tuple[str, ...] = (),
    out: Path | None = None,
    nudge_std: float = 0.0,
    nudge_after_s: float = 0.0,
    nudge_dims: NudgeDims = "all",
    alone_too: bool = False,
) -> None:
    """Evaluates policies over batched episodes and prints the results table.

    Args:
      task: registered task name (e.g. harvest).
      policy: baseline names (harvest: osc, gravity; ball_balance: pd, pd_clear), run directories or exported policy
        files, each optionally as NAME=WHAT to name its row (e.g. osc_rl=runs/harvest_sac). A trained policy plays
        in the task config it was trained with, --override on top; a baseline in the default config. Every
        policy is scored with the default reward weights (--override on top), not those it was trained with.
      episodes: number of episodes, all run side by side in one batch.
      seed: PRNG seed of the episodes' layouts.
      override: task config overrides as key=value (e.g. n_branches=2 kp=50.0), for every policy.
      out: results JSON to write or update (default runs/eval/TASK_table.json; the published tables are
        benchmarks/results/TASK_table.json, which the experiments/ scripts name).
      nudge_std: > 0: every policy plays with Gaussian noise of this std (action units) added to its actions
        (clipped to [-1, 1]), a rule beside the policy (mjx_harvest/nudge.py); each row names its nudge.
      nudge_after_s: the episode time [s] from which on the nudge is added (e.g. 3: only to an arm that has
        not harvested by then).
      nudge_dims: the action components nudged: all; for harvest also target (x_desired) or null (tau_null).
      alone_too: with a nudge, every policy also plays alone, first, from the same compiled program: its row is
        NAME, the nudged one's NAME_nudged.
    """
    if episodes < 1:
        raise SystemExit(f"--episodes must be >= 1, got {episodes}")
    if not nudge_std >= 0:
        raise SystemExit(f"--nudge-std must be >= 0, got {nudge_std}")
    if alone_too and nudge_std == 0:
        raise SystemExit("--alone-too plays every policy alone beside its nudged row: give the nudge (--nudge-std > 0)")
    if task not in TASK_TABLES:
        raise SystemExit(f"task {task!r} has no results table to evaluate into; tasks with one: "
                         f"{', '.join(TASK_TABLES)}")
    table = TASK_TABLES[task]
    overrides = parse_overrides(override)
    env = registry.make(task, **overrides)
    chosen = [resolve(task, text, env) for text in policy]
    nudge = {"std": nudge_std, "after_s": nudge_after_s, "dims": nudge_dims}
    plays = _plays(task, chosen, overrides, nudge if nudge_std > 0 else {}, alone_too)
    if nudge_std > 0:
        console.print(f"every policy plays {'alone and ' if alone_too else ''}nudged: noise of std {nudge_std:g} "
                      f"from {nudge_after_s:g} s on, on --nudge-dims {nudge_dims} (a rule beside the policy)")
    _say_reward_weights(chosen, env.config)
    enable_compile_cache()
    rows = _run_policies(plays, episodes, seed, table.summarise)
    nudged = {p.choice.name for p in plays if float(p.nudge.std) > 0}
    rows = {name: {**row, "nudge": nudge} if name in nudged else row for name, row in rows.items()}
    training = {p.choice.name: _training_row(p.choice.training) for p in plays if p.choice.training}
    table.print(rows, console, training)
    out = out or Path("runs") / "eval" / f"{task}_table.json"
    table.update(out, rows, episodes, training)
    console.print(f"wrote {out}")


def trace(
    task: Annotated[str, tyro.conf.Positional],
    policy: tuple[str, ...] = ("osc",),
    episodes: int = 4,
    seconds: float | None = None,
    seed: int = 0,
    quantities: tuple[str, ...] = (),
    override: tuple[str, ...] = (),
    out: Path | None = None,
) -> None:
    """Plots a few episodes of each policy step by step: the reward and every metric the env
    reports, against time, one panel each (a PNG), and prints when each episode ended.

    Args:
      task: registered task name (e.g. ball_balance).
      policy: as for eval: baseline names, run directories or exported policy files, each optionally as NAME=WHAT.
      episodes: episodes per policy, the same layouts for every policy.
      seconds: how much of each episode to trace (default: all of it).
      seed: PRNG seed of the episodes' layouts.
      quantities: the panels, in this order (default: reward and every metric).
      override: task config overrides as key=value.
      out: the PNG to write (default runs/eval/TASK_trace.png).
    """
    if episodes < 1 or (seconds is not None and seconds <= 0):
        raise SystemExit(f"--episodes must be >= 1 and --seconds > 0, got {episodes} and {seconds}")
    if task not in TASK_TABLES:
        raise SystemExit(f"task {task!r} has no policies to trace; tasks with them: {', '.join(TASK_TABLES)}")
    overrides = parse_overrides(override)
    env = registry.make(task, **overrides)
    chosen = [resolve(task, text, env) for text in policy]
    _say_reward_weights(chosen, env.config)
    enable_compile_cache()
    traces, dt_s = {}, {}
    for choice in chosen:
        env = registry.make(task, **{**choice.task_config, **overrides})
        dt = dt_s[choice.name] = env.config.control_dt_s
        steps = env.episode_length if seconds is None else max(1, min(env.episode_length, round(seconds / dt)))
        params = env.default_params().replace(**choice.param_overrides)
        with console.status(f"tracing {choice.name}: {episodes} episodes of {steps} steps"):
            traces[choice.name] = jax.device_get(jax.jit(make_trace(env, choice.policy, episodes, steps))(
                jax.random.PRNGKey(seed), params))
        ends = ", ".join(f"{n * dt:.2f}" for n in episode_ends(traces[choice.name]))
        console.print(f"{choice.name}: episodes ran {ends} s (of {steps * dt:.2f} s traced)")
    out = plot_trace(traces, dt_s, out or Path("runs") / "eval" / f"{task}_trace.png", quantities)
    console.print(f"wrote {out}")


class Play(NamedTuple):
    """A policy as ``eval`` plays it: ``choice`` in ``env`` (its task config, ``--override`` on
    top) with the ``Nudge`` ``nudge`` (std 0: none)."""

    choice: EvalPolicy
    env: Env
    nudge: Nudge


def _play(task: str, choice: EvalPolicy, overrides: dict, nudge: dict) -> Play:
    """``choice`` in its env with ``nudge`` (std, after_s, dims; {}: none), checked against
    the task config it plays in, before anything compiles."""
    env = registry.make(task, **{**choice.task_config, **overrides})
    return Play(choice, env, make_nudge(task, env.config, env.action_size, **nudge) if nudge
                else no_nudge(env.action_size))


def _plays(task: str, chosen: list[EvalPolicy], overrides: dict, nudge: dict, alone_too: bool) -> list[Play]:
    """Every policy of ``chosen`` with ``nudge`` (``_play``); with ``alone_too``, each
    first alone under its own name, then nudged as NAME_nudged."""
    if not alone_too:
        return [_play(task, choice, overrides, nudge) for choice in chosen]
    return [play for choice in chosen for play in (
        _play(task, choice, overrides, {}), _play(task, choice._replace(name=f"{choice.name}_nudged"), overrides, nudge))]


def _say_reward_weights(chosen: list[EvalPolicy], config) -> None:
    """Tells of each policy trained with other reward weights than ``config``'s, which score it."""
    for choice in chosen:
        if choice.trained_reward:
            trained = ", ".join(f"{k}={v:g}" for k, v in choice.trained_reward.items())
            scored = ", ".join(f"{k}={getattr(config, k):g}" for k in choice.trained_reward)
            console.print(f"{choice.name}: trained with {trained}; scored with the evaluated config's {scored} "
                          "(--override changes it)")


def _training_row(summary: dict) -> dict:
    return {k: summary[k] for k in ("algo", "wall_clock_s", "env_steps", "seeds", "finished", "device", "commit",
                                    "command", "stages") if k in summary}


def _run_policies(plays: list[Play], episodes: int, seed: int, summarise) -> dict[str, dict]:
    """A results row per policy, its episodes played in segments (``make_segments``) with a
    progress bar; policies of one task config share its compiled reset, policies of one
    architecture (``EvalPolicy.program``) too share the compiled steps, their weights and
    nudges its inputs; both programs go to the compilation cache, for later runs too."""
    rows, starts, advances = {}, {}, {}
    with Progress(console=console, transient=True) as progress:
        for choice, env, nudge in plays:
            config_key = repr(sorted(choice.task_config.items()))
            segments = make_segments(env, nudgeable(choice.act), episodes)
            start = starts.setdefault(config_key, jax.jit(segments.start))
            advance = advances.setdefault((choice.program, config_key), jax.jit(segments.advance))
            params = env.default_params().replace(**choice.param_overrides)
            began = time.perf_counter()
            played = start(jax.random.PRNGKey(seed), params)
            played = _play_segments(f"{choice.name}: {episodes} episodes", segments,
                                    functools.partial(advance, inputs=(choice.weights, nudge)), played, progress,
                                    env.episode_length)
            rows[choice.name] = {**summarise(played.totals), "wall_clock_s": time.perf_counter() - began}
            if rows[choice.name]["nan_action_episodes"]:
                console.print(f"[red]{choice.name}: {rows[choice.name]['nan_action_episodes']} episodes had NaN "
                              "actions (replaced by 0)")
    return rows


def _play_segments(label: str, segments, advance, played, progress: Progress, steps: int):
    """``played`` advanced through all of ``segments``, on a bar of ``steps`` env steps named
    ``label``; a log file, which gets no live bar, gets a line every tenth of the way."""
    bar = progress.add_task(label, total=steps)
    began = time.perf_counter()
    for done in range(1, segments.count + 1):
        played = jax.block_until_ready(advance(played))
        progress.update(bar, completed=done * segments.steps_per_segment)
        if not console.is_terminal and done % max(1, segments.count // 10) == 0:
            console.print(f"{label}: {done * segments.steps_per_segment}/{steps} steps at "
                          f"{time.perf_counter() - began:.0f} s")
    return played


def train(
    task: Annotated[str | None, tyro.conf.Positional] = None,
    algo: Literal["sac", "ppo"] = "sac",
    seeds: int = 1,
    seed: int = 0,
    num_envs: int | None = None,
    total_env_steps: int | None = None,
    config: tuple[str, ...] = (),
    override: tuple[str, ...] = (),
    preset: Literal["auto", "cpu", "gpu"] = "auto",
    out: Path | None = None,
    resume: Path | None = None,
    init_from: Path | None = None,
    checkpoint_every: int = 1,
    eval_every: int = 5,
    time_limit_s: float = math.inf,
    compile_only: bool = False,
) -> None:
    """Trains a policy; writes the run directory (config, metrics, TensorBoard, checkpoints,
    curves.png, the exported policy).

    Args:
      task: registered task name (e.g. harvest); not needed with --resume.
      algo: the learner.
      seeds: seeds trained side by side in one program (jax.vmap).
      seed: the first PRNG seed.
      num_envs: parallel envs per seed (default: the preset's).
      total_env_steps: env steps per seed (default: the preset's).
      config: learner config fields as key=value (e.g. learning_rate=3e-4 batch_size=256).
      override: task config overrides as key=value (e.g. null_space=false).
      preset: the learner defaults: auto picks gpu when jax runs on a GPU, else cpu.
      out: the run directory (default runs/TASK_ALGO).
      resume: continue the run in this directory from its last checkpoint.
      init_from: start a new run from this run's learned networks, temperature and
        observation statistics (its latest checkpoint, best seed; without checkpoints, its
        exported weights), e.g. for a curriculum with other --override values; optimisers,
        buffer and env steps start fresh.
      checkpoint_every: save a checkpoint every this many chunks (and after the last).
      eval_every: evaluate the deterministic policy every this many chunks (and after the
        last; 0: only at the end); logged as eval_<metric> (e.g. eval_success).
      time_limit_s: a wall-clock budget in seconds for this command, compilation included:
        stop after the chunk past which one more would end beyond it, evaluated,
        checkpointed, exported and plotted as a finished run is; --resume continues it.
      compile_only: compile the programs of the run these options describe into the
        compilation cache and stop, training nothing and writing no run directory; the run
        itself, started later, then loads them. --init-from is not read (it changes no
        program), so the next stage of a curriculum compiles while its source still trains.
    """
    enable_compile_cache()
    if checkpoint_every < 1 or eval_every < 0:
        raise SystemExit(f"--checkpoint-every must be >= 1 and --eval-every >= 0, got {checkpoint_every} "
                         f"and {eval_every}")
    if not time_limit_s > 0:
        raise SystemExit(f"--time-limit-s must be > 0 seconds, got {time_limit_s}")
    if resume is not None and init_from is not None:
        raise SystemExit("--resume continues a run and --init-from starts a new one: give one of them")
    if resume is not None and compile_only:
        raise SystemExit("--compile-only compiles a new run's programs: give that run's options, not --resume")
    if resume is not None:
        run_dir = RunDir(resume)
        spec = run_dir.read_spec()
        if task not in (None, spec.task):
            raise SystemExit(f"{resume} is a run of {spec.task!r}, not {task!r}")
    else:
        if task is None:
            raise SystemExit("name a task (e.g. `mjx-harvest train harvest`) or --resume RUN_DIR")
        spec = _new_spec(task, algo, seeds, seed, num_envs, total_env_steps, config, override, preset, init_from)
        if compile_only:
            return compile_ahead(spec)
        run_dir = RunDir(out or Path("runs") / f"{task}_{algo}")
    console.print(f"{'resuming' if resume else 'training'} {spec.task} with {spec.algo}, {spec.seeds} seed(s), "
                  f"{spec.algo_config.num_envs} envs each, {spec.algo_config.total_env_steps:,} env steps: {run_dir.root}")
    summary = _train_with_progress(run_dir, spec, resume is not None, checkpoint_every, eval_every, time_limit_s)
    returns = ", ".join("-" if r is None else f"{r:.3f}" for r in summary["eval_return"])
    if not summary["finished"]:
        console.print(f"stopped by --time-limit-s {time_limit_s:g} at {summary['env_steps']:,} of "
                      f"{spec.algo_config.total_env_steps:,} env steps; continue with "
                      f"`mjx-harvest train --resume {run_dir.root}`")
    console.print(f"done in {summary['wall_clock_s']:.0f} s; evaluation return per seed: {returns}; "
                  f"exported seed {summary['best_seed']} to {run_dir.policy}; curves in {run_dir.curves}")
    if run_dir.best_policy_info.exists():  # absent only where every evaluation was NaN
        best = policy_info(run_dir.best_policy)
        console.print(f"the best evaluation (chunk {best['chunk'] + 1}, seed {best['seed']}, eval_score "
                      f"{best['evaluation']['eval_score']:.3f}) is exported to {run_dir.best_policy}")


def compile_ahead(spec: RunSpec) -> None:
    """Compiles ``spec``'s programs into the compilation cache (``train --compile-only``)."""
    console.print(f"compiling {spec.task} with {spec.algo} ({spec.seeds} seed(s), {spec.algo_config.num_envs} envs "
                  f"each) into the compilation cache {DEFAULT_CACHE_DIR}")
    start = time.perf_counter()
    compile_run(spec)
    console.print(f"compiled in {time.perf_counter() - start:.0f} s; the run with these options loads its "
                  "programs from the cache")


def _new_spec(task, algo, seeds, seed, num_envs, total_env_steps, config, override, preset, init_from) -> RunSpec:
    if seeds < 1:
        raise SystemExit(f"--seeds must be >= 1, got {seeds}")
    fields = {**train_presets.preset(task, algo, preset), **parse_overrides(config)}
    fields.update({k: v for k, v in (("num_envs", num_envs), ("total_env_steps", total_env_steps)) if v is not None})
    return RunSpec.new(task, algo, fields, parse_overrides(override), seeds, seed,
                       None if init_from is None else str(init_from))


def _train_with_progress(run_dir: RunDir, spec: RunSpec, resume: bool, checkpoint_every: int, eval_every: int,
                         time_limit_s: float) -> dict:
    """``train_run`` with a progress bar of chunks showing the latest training return (a line
    per chunk where the output is not a terminal, as in a batch job's log)."""
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TextColumn("{task.fields[status]}"))
    with Progress(*columns, console=console) as progress:
        bar = progress.add_task("compiling", total=None, status="")

        def on_compiled(seconds: float) -> None:
            progress.update(bar, description="chunks")
            console.print(f"compiled in {seconds:.0f} s")

        def on_chunk(done: int, total: int, rows: list[dict]) -> None:
            finished = [r["episode_return"] for r in rows if r["episode_return"] is not None]
            status = f"env steps {rows[0]['env_steps']:,}"
            if finished:
                status += f"  return {sum(finished) / len(finished):.3f}"
            if "eval_score" in rows[0]:
                status += f"  eval {sum(r['eval_score'] for r in rows) / len(rows):.3f}"
            progress.update(bar, completed=done, total=total, status=status)
            if not console.is_terminal:  # a log file gets no live bar: one line per chunk instead
                console.print(f"chunk {done}/{total} at {progress.tasks[bar].elapsed:.0f} s: {status}")

        try:
            return train_run(run_dir, spec, resume=resume, checkpoint_every=checkpoint_every,
                             eval_every=eval_every, on_chunk=on_chunk, on_compiled=on_compiled,
                             time_limit_s=time_limit_s)
        except KeyboardInterrupt:
            raise SystemExit(f"interrupted; continue from the last checkpoint with "
                             f"`mjx-harvest train --resume {run_dir.root}`") from None


def export(run_dir: Annotated[Path, tyro.conf.Positional], seed: int | None = None) -> None:
    """Exports a run's deterministic policy (observation normalisation folded in) as a
    jax.export artifact, RUN_DIR/policy.jaxexport, with its weights beside it
    (policy.weights.msgpack), from its latest checkpoint; for a run copied without its
    checkpoints, from those weights (e.g. again under an older jax than the one that wrote it).

    Args:
      run_dir: the run directory.
      seed: which seed of a several-seed run (default: the best one, else 0).
    """
    run = RunDir(run_dir)
    chosen = export_run(run, seed)
    console.print(f"exported seed {chosen} to {run.policy} (load it with mjx_harvest.load_policy)")


def plot(run_dir: Annotated[Path, tyro.conf.Positional], metrics: tuple[str, ...] = (), out: Path | None = None) -> None:
    """Plots a run's learning curves from its metrics.jsonl.

    Args:
      run_dir: the run directory.
      metrics: the metrics to plot, one panel each in this order (default: all of them).
      out: the PNG to write (default RUN_DIR/curves.png).
    """
    run = RunDir(run_dir)
    plot_curves(run, run.read_spec(), metrics, out)
    console.print(f"wrote {out or run.curves}")


def reject_repeated_flags(argv: list[str]) -> None:
    """Raises ValueError where an option that takes several values (``--config``,
    ``--override``, ``--policy``, ``--metrics``) is given more than once: the parser would keep
    only the last one's values and drop the others without a word."""
    for flag in MULTI_VALUE_FLAGS:
        count = sum(arg == flag or arg.startswith(flag + "=") for arg in argv)
        if count > 1:
            raise ValueError(f"{flag} is given {count} times, and only the last would count: "
                             f"give all its values after one {flag} (e.g. {flag} A B)")


def main() -> None:
    """Entry point of the ``mjx-harvest`` console script."""
    try:
        reject_repeated_flags(sys.argv[1:])
        tyro.extras.subcommand_cli_from_dict({"train": train, "export": export, "eval": evaluate, "trace": trace,
                                              "plot": plot},
                                             prog="mjx-harvest")
    except (ValueError, TypeError, FileNotFoundError, FileExistsError, CheckpointError, TrainingDiverged) as error:
        raise SystemExit(f"error: {error}") from None


if __name__ == "__main__":
    main()
