"""The host loop of a training run: compiled chunks, checkpoints, metrics, the export.

``train_run(run_dir, spec)`` trains ``spec.seeds`` seeds side by side (``jax.vmap`` of one
learner's chunk), and after every chunk writes the metrics, checks them for NaN and saves
an orbax checkpoint, so that ``train_run(run_dir, resume=True)`` continues a killed run
and ends with exactly the state an uninterrupted run reaches. At the end it evaluates each
seed, exports the best seed's deterministic policy and plots the learning curves. Whenever
an evaluation beats every earlier one of the run, that chunk's best seed is exported as
well (``policy_best.jaxexport``), so a run cut short or past its peak keeps its best policy.
Each export writes the seed's learned weights beside its artifact (``policy_weights``), from
which ``exported_seed`` rebuilds the policy under any jax where the checkpoints are gone.

NaN policy: a non-finite loss or metric (from the learner or from the physics feeding it)
stops the run with ``TrainingDiverged``, naming the chunk, the env step and the last good
checkpoint, which is never overwritten by the diverged state.
"""

import dataclasses
import json
import math
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable

import jax
import jax.numpy as jnp
import numpy as np

from mjx_harvest import checkpoints, registry, warm_start
from mjx_harvest.agents import chunks
from mjx_harvest.agents.set_encoder import sets_to_encode
from mjx_harvest.algorithms import get_algorithm
from mjx_harvest.env import Env
from mjx_harvest.export import export_policy, policy_info
from mjx_harvest.metrics_log import MetricsLog
from mjx_harvest.policy_weights import load_weights, save_weights, weights_path
from mjx_harvest.provenance import command_line, device_name, git_commit
from mjx_harvest.run_dir import RunDir, RunSpec

# Metrics that are NaN by design when nothing happened (no episode ended in the chunk).
_MAY_BE_NAN = {"episode_return"}


class TrainingDiverged(RuntimeError):
    """A chunk produced a non-finite metric."""


@dataclasses.dataclass
class Compiled:
    """The programs of one run over its seeds (``over_seeds``), compiled ahead of time
    (``compile_run``), and the shapes of its train state: ``init(keys)``, ``chunk(state)``,
    ``evaluate(state, keys)``, the env's params bound into init and evaluate."""

    env: Env
    init: Callable
    chunk: Callable
    rest_chunk: Callable | None
    evaluate: Callable
    lengths: list[int]
    state_like: Any


def make_env(spec: RunSpec) -> Env:
    """The env of ``spec``'s task and task config."""
    return registry.make(spec.task, **dataclasses.asdict(spec.task_config))


def build_run(spec: RunSpec) -> tuple[Env, chunks.Chunked]:
    """The env and the chunked learner of ``spec``, nothing traced yet."""
    env = make_env(spec)
    return env, get_algorithm(spec.algo).make_chunked(spec.algo_config, env)


def state_like(spec: RunSpec, chunked: chunks.Chunked) -> Any:
    """The shapes and dtypes of the run's train state [seeds, ...] (traced, not compiled)."""
    return jax.eval_shape(over_seeds(chunked.init, spec.seeds), seed_keys(spec))


def trace_run(spec: RunSpec) -> tuple[Env, list[int], Any, dict[str, jax.stages.Traced]]:
    """Builds the run of ``spec`` and traces its programs over seeds one after the other:
    (env, chunk lengths, the train state's shapes [seeds, ...], {name: traced program}) with
    the programs ``init(keys, env_params)``, ``chunk(state)``, ``evaluate(state, keys,
    env_params)`` and, where the last chunk is shorter, ``rest_chunk(state)``. The env's
    traced params are arguments (``seed_env_params``), not constants: runs that differ only
    in them lower to the same programs, which JAX's compilation cache then serves. The
    state's shapes are init's traced output, so init is traced once."""
    env, chunked = build_run(spec)
    lengths = chunked.chunk_lengths()
    params = seed_env_params(env, spec.seeds)
    traced = {"init": trace_program(chunked.init, spec.seeds, seed_keys(spec), params)}
    like = traced["init"].out_info
    later = {"chunk": (chunked.chunk, (like,)), "evaluate": (chunked.evaluate, (like, eval_keys(spec), params))}
    if lengths[-1] != chunked.chunk_train_steps:
        later["rest_chunk"] = (chunked.make_chunk(lengths[-1]), (like,))
    traced.update({name: trace_program(program, spec.seeds, *args) for name, (program, args) in later.items()})
    return env, lengths, like, traced


def over_seeds(program: Callable, seeds: int) -> Callable:
    """``program`` on arguments and results with a leading seed axis [seeds, ...]: its
    ``jax.vmap``, or for one seed the program itself between dropping and adding that axis.
    Both give the same shapes, but vmapping retraces the bodies of the env's nested scans
    and while loops: on harvest PPO's CPU run one seed traces in a third of the time."""
    if seeds > 1:
        return jax.vmap(program)

    def one_seed(*args: Any) -> Any:
        result = program(*jax.tree.map(lambda x: x[0], args))
        return jax.tree.map(lambda x: x[None], result)

    return one_seed


def trace_program(program: Callable, seeds: int, *args: Any) -> jax.stages.Traced:
    """``program`` over ``seeds`` seeds (``over_seeds``) traced for ``args`` [seeds, ...] (not lowered)."""
    return jax.jit(over_seeds(program, seeds)).trace(*args)


def compile_programs(lowered: dict[str, jax.stages.Lowered], workers: int | None = None) -> dict[str, Any]:
    """{name: executable}: the programs compiled side by side in ``workers`` threads (default
    one per program; 1: one after the other), XLA's compilation running outside the GIL."""
    with ThreadPoolExecutor(workers or len(lowered)) as pool:
        return dict(zip(lowered, pool.map(lambda program: program.compile(), lowered.values())))


def compile_run(spec: RunSpec) -> Compiled:
    """The run of ``spec`` with its programs traced and lowered one after the other, then
    compiled in parallel (``compile_programs``)."""
    env, lengths, like, traced = trace_run(spec)
    executables = compile_programs({name: program.lower() for name, program in traced.items()})
    params = seed_env_params(env, spec.seeds)
    return Compiled(env=env, init=lambda keys: executables["init"](keys, params), chunk=executables["chunk"],
                    rest_chunk=executables.get("rest_chunk"),
                    evaluate=lambda state, keys: executables["evaluate"](state, keys, params), lengths=lengths,
                    state_like=like)


def seed_env_params(env: Env, seeds: int) -> Any:
    """The env's traced default params, each leaf repeated over a leading seed axis [seeds, ...]."""
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (seeds, *jnp.shape(x))), env.default_params())


def seed_keys(spec: RunSpec) -> jax.Array:
    """[seeds] PRNG keys of the run (``init``'s)."""
    return jax.random.split(jax.random.PRNGKey(spec.seed), spec.seeds)


def eval_keys(spec: RunSpec) -> jax.Array:
    """[seeds] PRNG keys of the evaluations, split from ``seed_keys``: every evaluation of a
    run plays the same episodes."""
    return jax.vmap(lambda k: jax.random.split(k)[1])(seed_keys(spec))


def evaluate_seeds(spec: RunSpec, compiled: Compiled, state: Any) -> dict[str, np.ndarray]:
    """``eval_<name>``: [seeds] means over the evaluation episodes of every per-episode
    total (``eval_score`` the return; ``eval_success`` the success rate of harvest, ...)."""
    totals = jax.device_get(compiled.evaluate(state, eval_keys(spec)))
    return {f"eval_{name}": np.asarray(v, dtype=float).mean(axis=-1) for name, v in totals.items()}


def check_finite(row: dict[str, np.ndarray], chunk: int, last_saved: int, run_dir: RunDir) -> None:
    """Raises TrainingDiverged naming the first non-finite metric of ``row``."""
    for name, values in row.items():
        bad = ~np.isfinite(np.asarray(values, dtype=float))
        if name not in _MAY_BE_NAN and bad.any():
            seed = int(np.argmax(bad))
            raise TrainingDiverged(
                f"metric {name!r} is {values[seed]} for seed {seed} in chunk {chunk} (env steps "
                f"{int(row['env_steps'][seed])}); the last good checkpoint is chunk {last_saved} in "
                f"{run_dir.checkpoints}: lower learning_rate or check the task's physics, then "
                "resume from it with --resume")


def _start(run_dir: RunDir, spec: RunSpec, compiled: Compiled, mgr, resume: bool) -> tuple[int, Any, float]:
    """``(chunks_done, state, wall_clock_s so far)`` of a fresh or resumed run."""
    if resume:
        done, state, progress = checkpoints.restore_latest(mgr, compiled.state_like)
        return done, state, progress["wall_clock_s"]
    state = compiled.init(seed_keys(spec))
    return 0, warm_started(spec, state, compiled.env) if spec.init_from else state, 0.0


def check_warm_start(spec: RunSpec) -> None:
    """Refuses ``spec.init_from`` before anything compiles: a run of another learner or task,
    one with nothing to start from (``warm_start.source_of``), one that observes a part of
    the observation that ``spec``'s task config does not (``warm_start.input_rows``), or one
    whose networks encode sets of items where ours observes more (``refuse_widening_sets``)."""
    _, source_spec = warm_start.source_of(spec)
    source_env, env = make_env(source_spec), make_env(spec)
    rows = warm_start.input_rows(source_env.observation_blocks, env.observation_blocks)
    encodes_sets = bool(sets_to_encode(source_spec.algo_config.set_width, source_env.observation_sets))
    warm_start.refuse_widening_sets(rows, env.observation_size, encodes_sets)


def warm_started(spec: RunSpec, state: Any, env: Env) -> Any:
    """The fresh ``state`` [seeds, ...] of ``spec``'s ``env`` with the learned fields of
    ``spec.init_from``'s best seed (``warm_start``; ``exported_seed``: its latest checkpoint,
    else its exported weights)."""
    source, source_spec = warm_start.source_of(spec)
    source_env, source_chunked = build_run(source_spec)
    _, seed_state = exported_seed(source, source_spec, source_chunked)
    return warm_start.apply(state, learned_fields(spec.algo, seed_state), source_env.observation_blocks,
                            env.observation_blocks)


def learned_fields(algo: str, seed_state: Any) -> dict[str, Any]:
    """{field: pytree} of one seed's train state that ``algo`` learns (``learned_fields``)."""
    return {name: getattr(seed_state, name) for name in get_algorithm(algo).learned_fields}


def exported_seed(run_dir: RunDir, spec: RunSpec, chunked: chunks.Chunked, seed: int | None = None
                  ) -> tuple[int, Any]:
    """``(seed, its train state)``: seed ``seed`` (default: the run's best seed) of the latest
    checkpoint; for a run without checkpoints (copied without them), the seed its
    ``policy.jaxexport`` holds, rebuilt from the weights beside it, with only the learned
    fields filled in (the rest ``jax.ShapeDtypeStruct``s). Raises CheckpointError where the
    run has neither, ValueError where ``seed`` is another than the weights' (``chunked``:
    ``build_run(spec)``'s)."""
    if checkpoints.has_checkpoint(run_dir.checkpoints):
        seed = run_dir.best_seed() if seed is None else seed
        return seed, jax.tree.map(lambda x: x[seed], latest_state(run_dir, spec, chunked))
    weights = weights_path(run_dir.policy)
    if not weights.is_file():
        raise checkpoints.CheckpointError(f"{run_dir.root} has neither a checkpoint nor exported weights "
                                          f"({weights.name}): train it first, or copy it with its checkpoints")
    saved = policy_info(run_dir.policy)["seed"]
    if seed is not None and seed != saved:
        raise ValueError(f"{run_dir.root} has no checkpoint, and its exported weights are seed {saved}'s, "
                         f"not seed {seed}'s: export seed {saved}, or copy the run with its checkpoints")
    return saved, weights_state(spec, chunked, weights)


def weights_state(spec: RunSpec, chunked: chunks.Chunked, weights: Path) -> Any:
    """One seed's train state with the learned fields saved at ``weights``
    (``policy_weights``), the rest ``jax.ShapeDtypeStruct``s (``chunked``: ``build_run(spec)``'s)."""
    like = jax.eval_shape(chunked.init, seed_keys(spec)[0])
    return like.replace(**load_weights(weights, learned_fields(spec.algo, like)))


def rebuilt_inference(artifact: Path) -> tuple[Callable[[Any, jax.Array], jax.Array], Any]:
    """``(act, params)``: the deterministic policy exported at ``artifact`` in a run directory
    as ``act(params, obs [..., obs]) -> action [..., act]`` and its ``params`` (weights and
    observation statistics), rebuilt under this jax from the weights beside it and the
    run's config.json (``Algorithm.deterministic_inference``, ``policy_params``)."""
    spec = RunDir(artifact.parent).read_spec()
    env, chunked = build_run(spec)
    seed_state = weights_state(spec, chunked, weights_path(artifact))
    algorithm = get_algorithm(spec.algo)
    return (algorithm.deterministic_inference(spec.algo_config, env),
            algorithm.policy_params(spec.algo_config, seed_state))


def latest_state(run_dir: RunDir, spec: RunSpec, chunked: chunks.Chunked) -> Any:
    """The train state [seeds, ...] of the run's latest checkpoint (``chunked`` built from
    ``spec``); CheckpointError if it has none."""
    mgr = checkpoints.manager(run_dir.checkpoints)
    try:
        return checkpoints.restore_latest(mgr, state_like(spec, chunked))[1]
    finally:
        mgr.close()


def refuse_existing_run(run_dir: RunDir) -> None:
    """Raises FileExistsError where ``run_dir`` already holds a run with checkpoints, before
    a new run would overwrite its config or spend minutes compiling."""
    if checkpoints.has_checkpoint(run_dir.checkpoints):
        raise FileExistsError(f"{run_dir.root} already holds a run with checkpoints: continue it with "
                              f"--resume {run_dir.root}, or choose another --out")


def train_run(run_dir: RunDir, spec: RunSpec | None = None, resume: bool = False, checkpoint_every: int = 1,
              eval_every: int = 0, on_chunk: Callable[[int, int, list[dict]], None] | None = None,
              on_compiled: Callable[[float], None] | None = None, time_limit_s: float = math.inf) -> dict:
    """Trains (or, with ``resume``, continues) the run in ``run_dir``; returns the summary.

    ``spec`` is required for a new run and read from ``run_dir`` on resume. Every
    ``eval_every`` chunks (0: never) and after the last one, the chunk's row gets the
    deterministic policy's evaluation (``evaluate_seeds``; its time counts in the wall
    clock), and the last one picks the exported seed. The run stops early, as if that chunk
    were its last, after the first chunk past which one more would end more than
    ``time_limit_s`` seconds after this call began (compilation included; a chunk's
    evaluation, log and checkpoint count in its length: ``stops_before_next``); a resume
    continues it. ``on_chunk(done, total, rows)`` is called after every chunk with
    its JSON rows, ``on_compiled(seconds)`` once the programs are compiled (for progress
    display).
    The summary (also ``RUN_DIR/summary.json``): per-seed ``eval_return``, the ``best_seed``
    whose policy was exported, ``wall_clock_s`` (compilation included, summed over resumes),
    ``env_steps`` (per seed), ``finished`` (False where the time limit stopped it) and
    ``compile_s`` (this call's seconds to its compiled programs, part of ``wall_clock_s``).
    """
    spec = run_dir.read_spec() if resume else spec
    if not resume:
        refuse_existing_run(run_dir)
        if spec.init_from:
            check_warm_start(spec)
        run_dir.write_spec(spec)
    run_dir.summary.unlink(missing_ok=True)  # a stopped run's, until this one ends
    start = time.perf_counter()
    compiled = compile_run(spec)
    compile_s = time.perf_counter() - start
    if on_compiled is not None:
        on_compiled(compile_s)
    mgr = checkpoints.manager(run_dir.checkpoints)
    try:
        state, wall_before, final_eval, stopped = _run_chunks(run_dir, spec, compiled, mgr, resume, checkpoint_every,
                                                              eval_every, on_chunk, start, start + time_limit_s)
    finally:
        mgr.close()
    return finish(run_dir, spec, compiled, state, wall_before + time.perf_counter() - start, final_eval,
                  finished=not stopped, compile_s=compile_s)


def _run_chunks(run_dir: RunDir, spec: RunSpec, compiled: Compiled, mgr, resume: bool, checkpoint_every: int,
                eval_every: int, on_chunk, start: float, deadline: float) -> tuple[Any, float, dict | None, bool]:
    """The chunks still to run, with metrics, NaN checks, evaluations and checkpoints, up to
    the one after which another would end past ``deadline`` (``time.perf_counter`` s);
    returns the final state, the wall clock of earlier (resumed) sessions, the last chunk's
    evaluation (None if no chunk was left to run) and whether the deadline stopped it."""
    done, state, wall_before = _start(run_dir, spec, compiled, mgr, resume)
    log = MetricsLog(run_dir.metrics, run_dir.tensorboard, spec.seeds, keep_chunks=done)
    wall = lambda: wall_before + time.perf_counter() - start  # noqa: E731
    last_saved, row, stop, cycle_s = done, None, False, 0.0
    best_score = best_eval_score(run_dir) if resume else -math.inf
    try:
        for chunk in range(done, len(compiled.lengths)):
            last = chunk == len(compiled.lengths) - 1
            fn = compiled.rest_chunk if last and compiled.rest_chunk else compiled.chunk
            began = time.perf_counter()
            new_state, row = fn(state)
            row = jax.device_get(row)
            check_finite(row, chunk, last_saved, run_dir)
            state = new_state
            stop = not last and stops_before_next(began, time.perf_counter(), cycle_s, deadline)
            if last or stop or (eval_every and (chunk + 1) % eval_every == 0):
                row.update(evaluate_seeds(spec, compiled, state))
                best_score = export_if_best(run_dir, spec, compiled.env, state, row, chunk, last, wall(), best_score)
            rows = log.write(chunk, wall(), row)
            if (chunk + 1) % checkpoint_every == 0 or last or stop:
                checkpoints.save(mgr, chunk + 1, state, {"wall_clock_s": wall()})
                last_saved = chunk + 1
            if on_chunk is not None:
                on_chunk(chunk + 1, len(compiled.lengths), rows)
            if stop:
                break
            cycle_s = time.perf_counter() - began
    finally:
        log.close()
    return state, wall_before, row, stop


def stops_before_next(began: float, computed: float, cycle_s: float, deadline: float) -> bool:
    """Whether the run should end with the chunk that began at ``began`` and was computed by
    ``computed`` (``time.perf_counter`` s): its whole cycle (computation, evaluation, log,
    checkpoint), taken as long as the last one, ``cycle_s`` (0 before the first; never
    shorter than this chunk's computation), and one more such cycle would end past
    ``deadline``."""
    cycle = max(computed - began, cycle_s)
    return began + 2 * cycle > deadline


def finish(run_dir: RunDir, spec: RunSpec, compiled: Compiled, state: Any, wall_clock_s: float,
           final_eval: dict | None = None, finished: bool = True, compile_s: float | None = None) -> dict:
    """Exports the best seed's policy by ``final_eval`` (the final state's ``evaluate_seeds``,
    computed if not given), plots, writes ``summary.json`` (``finished``: False for a run
    the time limit stopped; ``compile_s``: this command's seconds from its start to its
    programs compiled, part of ``wall_clock_s``; ``device``, ``commit`` and ``command``: the
    card or CPU, the code and the command line that trained it, a resumed run's the
    resume's)."""
    returns = (final_eval or evaluate_seeds(spec, compiled, state))["eval_score"]
    best = int(np.nanargmax(returns)) if not np.all(np.isnan(returns)) else 0
    export_seed(run_dir, spec, compiled.env, jax.tree.map(lambda x: x[best], state), best)
    plot_curves(run_dir, spec)
    summary = {"task": spec.task, "algo": spec.algo, "seeds": spec.seeds,
               "eval_return": [None if math.isnan(r) else float(r) for r in returns], "best_seed": best,
               "wall_clock_s": wall_clock_s, "env_steps": int(np.asarray(state.env_steps)[best]),
               "finished": finished, "compile_s": compile_s, "device": device_name(), "commit": git_commit(),
               "command": command_line()}
    run_dir.summary.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def plot_curves(run_dir: RunDir, spec: RunSpec, metrics: tuple[str, ...] = (), path: Path | None = None) -> None:
    """Writes ``path`` (default ``curves.png``) with ``metrics`` (default all); where
    matplotlib is missing (a bare GPU image), says how to plot later instead (``mjx-harvest
    plot RUN_DIR`` where it is installed)."""
    path = path or run_dir.curves
    try:
        from mjx_harvest.curves import plot_run
    except ImportError as error:
        warnings.warn(f"no {path} ({error}); plot it later with `mjx-harvest plot {run_dir.root}`")
        return
    plot_run(run_dir.metrics, path, f"{spec.task} / {spec.algo}", metrics)


def export_seed(run_dir: RunDir, spec: RunSpec, env: Env, seed_state: Any, seed: int, path: Path | None = None,
                extra_info: dict | None = None) -> None:
    """Exports one seed's deterministic policy to ``path`` (default ``run_dir.policy``),
    ``extra_info`` added to what its info file says."""
    act = get_algorithm(spec.algo).deterministic_policy(spec.algo_config, env, seed_state)
    info = {"task": spec.task, "task_config": dataclasses.asdict(spec.task_config), "algo": spec.algo,
            "seed": seed, "run_dir": run_dir.root.name, **(extra_info or {})}
    path = path or run_dir.policy
    export_policy(act, env.observation_size, path, info)
    save_weights(weights_path(path), learned_fields(spec.algo, seed_state))


def best_eval_score(run_dir: RunDir) -> float:
    """The ``eval_score`` of the run's best-evaluated policy so far (-inf before any)."""
    found = run_dir.best_policy_info.exists()
    return policy_info(run_dir.best_policy)["evaluation"]["eval_score"] if found else -math.inf


def export_if_best(run_dir: RunDir, spec: RunSpec, env: Env, state: Any, row: dict[str, np.ndarray], chunk: int,
                   last: bool, wall_clock_s: float, best_score: float) -> float:
    """Where the evaluated chunk ``chunk`` (``row``: metric -> [seeds], ``eval_*`` included)
    has a seed whose ``eval_score`` beats ``best_score``, exports the best such seed of
    ``state`` [seeds, ...] to ``run_dir.best_policy``, its info naming the chunk, the seed's
    evaluation and the training so far (as ``RunDir.training`` gives it); returns the best
    score now."""
    scores = np.asarray(row["eval_score"], dtype=float)
    if np.all(np.isnan(scores)) or np.nanmax(scores) <= best_score:
        return best_score
    seed = int(np.nanargmax(scores))
    evaluation = {name: float(np.asarray(values)[seed]) for name, values in row.items() if name.startswith("eval_")}
    training = {"algo": spec.algo, "seeds": spec.seeds, "wall_clock_s": wall_clock_s,
                "env_steps": int(np.asarray(row["env_steps"])[seed]), "finished": last}
    export_seed(run_dir, spec, env, jax.tree.map(lambda x: x[seed], state), seed, run_dir.best_policy,
                {"chunk": chunk, "evaluation": evaluation, "training": training})
    return float(scores[seed])


def export_run(run_dir: RunDir, seed: int | None = None) -> int:
    """Exports seed ``seed`` (default: the summary's best seed, else 0) of the run's latest
    checkpoint, or where it has none, again from its exported weights (``exported_seed``);
    returns the seed. Raises CheckpointError if the run has neither."""
    spec = run_dir.read_spec()
    if seed is not None and not 0 <= seed < spec.seeds:
        raise ValueError(f"--seed must be in [0, {spec.seeds - 1}] for this {spec.seeds}-seed run, got {seed}")
    env, chunked = build_run(spec)
    seed, seed_state = exported_seed(run_dir, spec, chunked, seed)
    export_seed(run_dir, spec, env, seed_state, seed)
    return seed
