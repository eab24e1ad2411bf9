"""The training run on the host: resume equals an uninterrupted run, export equals the
trained policy, and clear errors for missing or corrupt checkpoints and diverged metrics."""

import dataclasses
import json

import jax
import numpy as np
import pytest

import mjx_harvest
from mjx_harvest import checkpoints, cli, compile_cache, policies, provenance, trainer
from mjx_harvest.algorithms import get_algorithm
from mjx_harvest.checkpoints import CheckpointError
from mjx_harvest.run_dir import RunDir, RunSpec

SAC_SMALL = dict(num_envs=4, total_env_steps=4 * 14, buffer_size=256, batch_size=16, hidden=(16, 16),
                 learning_starts=16, updates_per_step=2, chunk_train_steps=4, eval_episodes=4)
PPO_SMALL = dict(num_envs=4, unroll_length=8, num_minibatches=2, update_epochs=1, hidden=(16, 16),
                 total_env_steps=32 * 5, chunk_train_steps=2, eval_episodes=4)


def spec_of(algo: str, fields: dict, task: str = "point_reach", seeds: int = 2, **task_overrides) -> RunSpec:
    return RunSpec.new(task, algo, fields, task_overrides, seeds=seeds, seed=3)


class Interrupt(Exception):
    """Stands in for a kill after some chunks."""


def stop_after(chunks: int):
    def on_chunk(done, total, rows):
        if done == chunks:
            raise Interrupt

    return on_chunk


def latest_state(run_dir: RunDir, spec: RunSpec):
    _, chunked = trainer.build_run(spec)
    mgr = checkpoints.manager(run_dir.checkpoints)
    try:
        return checkpoints.restore_latest(mgr, trainer.state_like(spec, chunked))
    finally:
        mgr.close()


def without_wall_clock(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_clock_s"} for r in rows]


@pytest.fixture(scope="module")
def sac_runs(tmp_path_factory):
    """An uninterrupted SAC run and one killed after 2 of its 4 chunks and resumed."""
    spec = spec_of("sac", SAC_SMALL)
    whole = RunDir(tmp_path_factory.mktemp("whole"))
    broken = RunDir(tmp_path_factory.mktemp("broken"))
    whole_summary = trainer.train_run(whole, spec, eval_every=2)
    with pytest.raises(Interrupt):
        trainer.train_run(broken, spec, eval_every=2, on_chunk=stop_after(2))
    assert latest_state(broken, spec)[0] == 2
    cut_training = broken.training()
    resumed_summary = trainer.train_run(broken, resume=True, eval_every=2)
    return spec, whole, broken, whole_summary, resumed_summary, cut_training


def test_resume_gives_the_uninterrupted_result(sac_runs):
    spec, whole, broken, whole_summary, resumed_summary, _ = sac_runs
    done_a, state_a, _ = latest_state(whole, spec)
    done_b, state_b, _ = latest_state(broken, spec)
    assert done_a == done_b == 4  # 14 train steps in chunks of 4, 4, 4, 2
    leaves_a, leaves_b = jax.tree.leaves(state_a), jax.tree.leaves(state_b)
    assert len(leaves_a) == len(leaves_b) > 10
    for a, b in zip(leaves_a, leaves_b):
        np.testing.assert_array_equal(a, b)
    assert int(state_a.update_steps[0]) > 0  # the run did learn, not just collect
    rows_a = [json.loads(line) for line in whole.metrics.read_text().splitlines()]
    rows_b = [json.loads(line) for line in broken.metrics.read_text().splitlines()]
    assert len(rows_a) == 4 * 2 and without_wall_clock(rows_a) == without_wall_clock(rows_b)
    evaluated = [r["chunk"] for r in rows_a if "eval_score" in r]
    assert evaluated == [1, 1, 3, 3]  # every 2nd chunk, both seeds
    assert rows_a[-1]["eval_score"] == pytest.approx(whole_summary["eval_return"][1], rel=1e-5)
    assert whole_summary["eval_return"] == resumed_summary["eval_return"]
    assert whole.curves.stat().st_size > 10_000 and any(whole.tensorboard.glob("seed1/events*"))


def test_a_cut_run_says_how_far_it_trained(sac_runs):
    """A killed run (no summary) reports its last logged chunk as unfinished training."""
    whole, broken, cut = sac_runs[1], sac_runs[2], sac_runs[5]
    assert {k: v for k, v in cut.items() if k != "wall_clock_s"} == {
        "algo": "sac", "seeds": 2, "env_steps": 2 * 4 * 4, "finished": False}  # 2 chunks of 4 steps of 4 envs
    kept = [json.loads(line) for line in broken.metrics.read_text().splitlines()]  # the resume kept chunks 0, 1
    assert cut["wall_clock_s"] == max(r["wall_clock_s"] for r in kept if r["chunk"] == 1) > 0
    assert whole.training() == {**sac_runs[3], "finished": True}


def test_a_time_limit_stops_at_a_chunk_and_a_resume_finishes_the_run(sac_runs, tmp_path):
    """Past its time limit at the first chunk (compiling alone takes longer), a run stops
    there as if it were its last: evaluated, checkpointed, exported, plotted, unfinished.
    Resumed without a limit, it ends where the uninterrupted run does."""
    spec, whole, _, whole_summary = sac_runs[:4]
    run = RunDir(tmp_path)
    stopped = trainer.train_run(run, spec, eval_every=2, time_limit_s=1e-6)
    assert stopped["finished"] is False and stopped["env_steps"] == 4 * 4  # one chunk of 4 steps of 4 envs
    assert run.training()["finished"] is False and latest_state(run, spec)[0] == 1
    rows = [json.loads(line) for line in run.metrics.read_text().splitlines()]
    assert [r["chunk"] for r in rows] == [0, 0] and all("eval_score" in r for r in rows)
    assert run.policy.exists() and run.best_policy.exists() and run.curves.exists()
    resumed = trainer.train_run(run, resume=True, eval_every=2)
    assert resumed["finished"] is True and resumed["eval_return"] == whole_summary["eval_return"]
    for a, b in zip(jax.tree.leaves(latest_state(whole, spec)[1]), jax.tree.leaves(latest_state(run, spec)[1])):
        np.testing.assert_array_equal(a, b)


def test_the_time_limit_counts_a_chunks_evaluation_and_checkpoint():
    """Hand-worked, --time-limit-s 380 and 37 s cycles of which 34 s compute the chunk: the
    chunk that began at 311 s (computed at 345 s) ends its cycle near 348 s and one more
    near 385 s, past the limit, so it is the last; counting the computation alone (345 +
    34 = 379 s) would run that one more and end 5 s late. The chunk before it (began 274
    s) is not the last, and a chunk slower than the last cycle counts as it ran."""
    assert trainer.stops_before_next(311.0, 345.0, 37.0, 380.0)
    assert not trainer.stops_before_next(274.0, 308.0, 37.0, 380.0)
    assert trainer.stops_before_next(300.0, 345.0, 37.0, 380.0)  # 45 s: 300 + 2 * 45 = 390 s
    assert not trainer.stops_before_next(0.0, 1.0, 0.0, 2.0)  # first chunk: 1 s each, two end at 2 s
    assert trainer.stops_before_next(0.0, 1.0, 0.0, 1.9)


def test_cli_rejects_a_time_limit_that_is_not_positive():
    with pytest.raises(SystemExit, match="--time-limit-s must be > 0 seconds, got 0"):
        cli.train("point_reach", time_limit_s=0)


def test_cli_says_how_to_continue_a_run_the_time_limit_stopped(tmp_path, capsys):
    config = tuple(f"{k}={v}" for k, v in PPO_SMALL.items())
    cli.train("point_reach", algo="ppo", config=config, out=tmp_path, time_limit_s=1e-6)
    said = "".join(capsys.readouterr().out.split())  # the console wraps long lines, paths too
    expected = (f"stopped by --time-limit-s 1e-06 at 64 of 160 env steps; continue with "
                f"`mjx-harvest train --resume {tmp_path}`")
    assert "".join(expected.split()) in said  # one chunk: 2 updates of 8 steps of 4 envs


@pytest.fixture
def cache_every_program(monkeypatch):
    """The compilation cache keeps programs of any compile time, also where the CLI enables
    it again: point_reach's compile in less than ``MIN_COMPILE_TIME_S`` on a fast machine."""
    option = "jax_persistent_cache_min_compile_time_secs"
    before = getattr(jax.config, option)
    monkeypatch.setattr(compile_cache, "MIN_COMPILE_TIME_S", 0.0)
    jax.config.update(option, 0.0)
    yield
    jax.config.update(option, before)


CACHE_HIT, CACHE_MISS = "/jax/compilation_cache/cache_hits", "/jax/compilation_cache/cache_misses"


def counting_cache_events(compile_run, seen: dict):
    """``compile_run`` that adds to ``seen`` the compilation cache's hits and misses while it
    compiles, and how many programs it compiled."""

    def counted(spec):
        def listen(event: str, **kwargs) -> None:
            if event in (CACHE_HIT, CACHE_MISS):
                seen[event] += 1

        jax.monitoring.register_event_listener(listen)
        try:
            compiled = compile_run(spec)
        finally:
            jax.monitoring.unregister_event_listener(listen)
        seen["programs"] += 3 + (compiled.rest_chunk is not None)
        return compiled

    return counted


def test_compile_only_caches_the_programs_of_a_stage_whose_source_still_trains(tmp_path, capsys, monkeypatch,
                                                                              cache_every_program):
    """``train --compile-only`` with a curriculum stage's options, its --init-from not yet
    trained, writes no run directory; the stage, started once its source has trained, then
    finds every program it compiles in the compilation cache (no miss, a hit per program)."""
    config = tuple(f"{k}={v}" for k, v in PPO_SMALL.items())
    source, stage = tmp_path / "source", tmp_path / "stage"
    options = dict(algo="ppo", config=config, override=("observe_distance=true",), init_from=source, out=stage)
    cli.train("point_reach", compile_only=True, **options)
    assert not stage.exists() and not source.exists()
    assert "compiled in" in capsys.readouterr().out
    cli.train("point_reach", algo="ppo", config=config, out=source)
    seen = {CACHE_HIT: 0, CACHE_MISS: 0, "programs": 0}
    monkeypatch.setattr(trainer, "compile_run", counting_cache_events(trainer.compile_run, seen))
    cli.train("point_reach", **options)
    assert (stage / "policy.jaxexport").exists()
    assert seen[CACHE_MISS] == 0 and seen[CACHE_HIT] >= seen["programs"] >= 3


def test_compile_only_refuses_resume(tmp_path):
    with pytest.raises(SystemExit, match="--compile-only compiles a new run's programs"):
        cli.train(resume=tmp_path, compile_only=True)


def test_the_summary_says_how_long_compilation_took(sac_runs):
    summary = sac_runs[3]
    assert 0 < summary["compile_s"] < summary["wall_clock_s"]


def test_the_seeds_differ(sac_runs):
    summary = sac_runs[3]
    assert len(summary["eval_return"]) == 2 and summary["eval_return"][0] != summary["eval_return"][1]


def test_one_seed_runs_the_program_as_its_vmap_does():
    """``over_seeds`` with one seed skips the vmap (faster to trace) and must give what the
    vmap gives: a PPO init and chunk on point_reach, compared leaf by leaf."""
    spec = spec_of("ppo", PPO_SMALL, seeds=1)
    _, chunked = trainer.build_run(spec)
    keys = trainer.seed_keys(spec)

    def init_and_chunk(over):
        return jax.jit(over(chunked.chunk))(jax.jit(over(chunked.init))(keys))

    direct, vmapped = init_and_chunk(lambda p: trainer.over_seeds(p, 1)), init_and_chunk(jax.vmap)
    assert jax.tree.structure(direct) == jax.tree.structure(vmapped)
    for a, b in zip(jax.tree.leaves(direct), jax.tree.leaves(vmapped)):
        assert a.shape == b.shape and a.shape[0] == 1
        np.testing.assert_allclose(np.asarray(a, np.float64), np.asarray(b, np.float64), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_runs_that_differ_in_a_traced_param_share_their_programs_and_keep_their_value(algo):
    """Two runs that differ only in a traced task parameter (point_reach's max_speed) lower
    every program to the same StableHLO, so the compilation cache serves the second; and
    the second's compiled init and evaluation still run at its own value: the evaluation
    equals one traced with that value as a constant (``chunked.evaluate``'s default)."""
    fields = SAC_SMALL if algo == "sac" else PPO_SMALL
    fast, slow = (spec_of(algo, fields, seeds=1, max_speed=speed) for speed in (1.0, 0.25))
    texts = [{name: p.lower().as_text() for name, p in trainer.trace_run(spec)[3].items()} for spec in (fast, slow)]
    assert texts[0] == texts[1]
    compiled = trainer.compile_run(slow)
    state = compiled.init(trainer.seed_keys(slow))
    np.testing.assert_array_equal(state.env_state.params.max_speed, 0.25)
    _, chunked = trainer.build_run(slow)
    with_constant = jax.jit(trainer.over_seeds(chunked.evaluate, 1))(state, trainer.eval_keys(slow))
    at_default = jax.jit(trainer.over_seeds(trainer.build_run(fast)[1].evaluate, 1))(state, trainer.eval_keys(slow))
    got = compiled.evaluate(state, trainer.eval_keys(slow))
    np.testing.assert_allclose(got["score"], with_constant["score"], rtol=1e-5)
    assert not np.allclose(got["score"], at_default["score"], rtol=1e-3)


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_exported_policy_acts_as_the_trained_one(algo, sac_runs, tmp_path):
    if algo == "sac":
        spec, run = sac_runs[0], sac_runs[1]
    else:
        spec, run = spec_of("ppo", PPO_SMALL), RunDir(tmp_path)
        trainer.train_run(run, spec)
    _, state, _ = latest_state(run, spec)
    seed = json.loads((run.root / "summary.json").read_text())["best_seed"]
    env = mjx_harvest.make(spec.task)
    act = get_algorithm(algo).deterministic_policy(spec.algo_config, env, jax.tree.map(lambda x: x[seed], state))
    obs = jax.random.normal(jax.random.PRNGKey(5), (7, env.observation_size)) * 2.0
    loaded = mjx_harvest.load_policy(run.policy)
    np.testing.assert_allclose(loaded(obs), act(obs), rtol=1e-5, atol=1e-6)
    assert float(np.abs(np.asarray(act(obs))).max()) > 1e-3  # a real, non-constant policy
    assert not np.allclose(loaded(obs)[0], loaded(obs)[1])
    info = json.loads(run.policy_info.read_text())
    assert info["task"] == "point_reach" and info["algo"] == algo and info["action_size"] == 2


def test_the_best_evaluation_is_exported_and_a_resume_keeps_it(sac_runs):
    """``policy_best`` is the chunk and seed with the highest ``eval_score`` in metrics.jsonl
    (the first of equals), in the uninterrupted run and the resumed one alike."""
    spec, whole, broken = sac_runs[:3]
    rows = [json.loads(line) for line in whole.metrics.read_text().splitlines()]
    top = max((r for r in rows if r.get("eval_score") is not None), key=lambda r: r["eval_score"])
    infos = [json.loads(run.best_policy_info.read_text()) for run in (whole, broken)]
    for info in infos:
        assert (info["chunk"], info["seed"]) == (top["chunk"], top["seed"])
        assert info["evaluation"]["eval_score"] == pytest.approx(top["eval_score"], rel=1e-6)
        assert info["training"]["env_steps"] == top["env_steps"]
    assert infos[0]["evaluation"] == infos[1]["evaluation"]
    obs = jax.random.normal(jax.random.PRNGKey(2), (5, mjx_harvest.make(spec.task).observation_size))
    np.testing.assert_array_equal(mjx_harvest.load_policy(whole.best_policy)(obs),
                                  mjx_harvest.load_policy(broken.best_policy)(obs))


def test_the_best_policy_is_the_best_chunk_not_the_last(tmp_path, monkeypatch):
    """With evaluation scores rigged to peak at the second of three chunks (seed 1), the
    best policy acts as that chunk's seed 1 did, not as the final policy, and ``eval``
    reports the training it had then."""
    spec = spec_of("ppo", PPO_SMALL)  # chunks of 2, 2 and 1 train steps of 32 env steps
    rigged = iter([[1.0, 0.0], [3.0, 5.0], [4.0, 2.0]])
    seen = []

    def evaluate(spec, compiled, state):
        seen.append(state)
        return {"eval_score": np.asarray(next(rigged))}

    monkeypatch.setattr(trainer, "evaluate_seeds", evaluate)
    run = RunDir(tmp_path)
    trainer.train_run(run, spec, eval_every=1)
    info = json.loads(run.best_policy_info.read_text())
    assert (info["chunk"], info["seed"], info["evaluation"]) == (1, 1, {"eval_score": 5.0})
    assert info["training"] == {"algo": "ppo", "seeds": 2, "wall_clock_s": info["training"]["wall_clock_s"],
                                "env_steps": 4 * 32, "finished": False}
    env = mjx_harvest.make(spec.task)
    at_peak = get_algorithm("ppo").deterministic_policy(spec.algo_config, env,
                                                        jax.tree.map(lambda x: x[1], seen[1]))
    obs = jax.random.normal(jax.random.PRNGKey(4), (6, env.observation_size)) * 2.0
    best = mjx_harvest.load_policy(run.best_policy)
    np.testing.assert_allclose(best(obs), at_peak(obs), rtol=1e-5, atol=1e-6)
    assert not np.allclose(best(obs), mjx_harvest.load_policy(run.policy)(obs), atol=1e-4)
    assert policies.resolve(spec.task, str(run.best_policy), env).training == info["training"]


def test_resume_without_checkpoint_is_an_error(tmp_path):
    run = RunDir(tmp_path)
    run.write_spec(spec_of("ppo", PPO_SMALL))
    with pytest.raises(CheckpointError, match="no checkpoint"):
        trainer.train_run(run, resume=True)
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        trainer.train_run(RunDir(tmp_path / "nothing"), resume=True)


def test_corrupt_checkpoint_is_an_error(tmp_path):
    run = RunDir(tmp_path)
    spec = spec_of("ppo", PPO_SMALL)
    with pytest.raises(Interrupt):
        trainer.train_run(run, spec, on_chunk=stop_after(1))
    for data in run.checkpoints.rglob("*"):
        if data.is_file() and "state" in data.parts and data.stat().st_size > 0 and "ocdbt" in data.name:
            data.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot be restored"):
        trainer.train_run(run, resume=True)


def test_an_interrupt_during_a_save_lets_it_land(tmp_path):
    """A Ctrl-C (or ``timeout -s INT``) that arrives while orbax finishes a checkpoint in its
    background thread still propagates, after the checkpoint is complete and restorable."""
    state = {"w": jax.numpy.arange(6.0).reshape(2, 3), "step": jax.numpy.asarray(7)}
    mgr = checkpoints.manager(tmp_path / "checkpoints")
    wait = mgr.wait_until_finished
    waits = []

    def interrupted_wait():
        waits.append(mgr.is_saving_in_progress())
        if len(waits) == 1:
            raise KeyboardInterrupt
        wait()

    mgr.wait_until_finished = interrupted_wait
    with pytest.raises(KeyboardInterrupt):
        checkpoints.save(mgr, 3, state, {"wall_clock_s": 1.5})
    assert waits[0], "the interrupt should arrive while the save is in flight"
    assert not mgr.is_saving_in_progress()
    mgr.close()
    fresh = checkpoints.manager(tmp_path / "checkpoints")
    step, restored, progress = checkpoints.restore_latest(fresh, state)
    fresh.close()
    assert step == 3 and progress == {"wall_clock_s": 1.5}
    np.testing.assert_array_equal(restored["w"], state["w"])
    assert int(restored["step"]) == 7


def test_a_new_run_does_not_overwrite_an_old_one(tmp_path, monkeypatch):
    """The refusal comes before the new run writes its config or compiles anything."""
    run = RunDir(tmp_path)
    trainer.train_run(run, spec_of("ppo", PPO_SMALL))
    config = run.config.read_text()
    monkeypatch.setattr(trainer, "compile_run", lambda spec: pytest.fail("compiled before refusing"))
    with pytest.raises(FileExistsError, match="--resume"):
        trainer.train_run(run, spec_of("ppo", {**PPO_SMALL, "learning_rate": 1e-2}))
    assert run.config.read_text() == config


def test_nan_stops_the_run_naming_the_last_checkpoint(tmp_path, monkeypatch):
    spec = spec_of("ppo", PPO_SMALL)
    real = trainer.compile_run

    def poisoned(spec):  # the third chunk's loss comes out NaN
        compiled = real(spec)
        chunk, calls = compiled.chunk, []

        def chunk_with_nan(state):
            state, row = chunk(state)
            calls.append(1)
            return state, {**row, "loss": row["loss"] * (np.nan if len(calls) == 3 else 1.0)}

        return dataclasses.replace(compiled, chunk=chunk_with_nan, rest_chunk=chunk_with_nan)

    monkeypatch.setattr(trainer, "compile_run", poisoned)
    run = RunDir(tmp_path)
    with pytest.raises(trainer.TrainingDiverged, match=r"'loss' is nan for seed 0 in chunk 2 .*checkpoint is chunk 2"):
        trainer.train_run(run, spec)
    assert latest_state(run, spec)[0] == 2  # the diverged state was not saved


def test_cli_trains_exports_and_evaluates_on_harvest(tmp_path, capsys):
    """A tiny harvest SAC run end to end through the CLI functions; its exported policy
    evaluates through the batched env and lands in the results table with its training."""
    out, table = tmp_path / "run", tmp_path / "table.json"
    fast = ("control_dt_s=0.02", "episode_s=0.2")
    config = ("num_envs=4", "buffer_size=256", "batch_size=16", "hidden=(16,16)", "learning_starts=8",
              "chunk_train_steps=2", "eval_episodes=4")
    cli.train("harvest", algo="sac", total_env_steps=16, config=config, override=fast, out=out, preset="cpu",
              eval_every=1)
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["chunk"] for r in rows] == [0, 1] and 0 <= rows[-1]["eval_success"] <= 1
    assert "chunk 2/2 at" in capsys.readouterr().out  # no terminal here: a line per chunk
    cli.export(out)
    cli.evaluate("harvest", policy=(f"osc_rl={out}",), episodes=4, override=fast, out=table)
    result = json.loads(table.read_text())
    assert set(result["rows"]) == {"osc_rl"} and result["rows"]["osc_rl"]["episodes"] == 4
    assert result["training"]["osc_rl"] == {"algo": "sac", "wall_clock_s": pytest.approx(
        json.loads((out / "summary.json").read_text())["wall_clock_s"]), "env_steps": 16, "seeds": 1,
        "finished": True, "device": provenance.device_name(), "commit": provenance.git_commit(),
        "command": provenance.command_line()}  # this process trained it
    with pytest.raises(FileExistsError, match="--resume"):
        cli.train("harvest", algo="sac", total_env_steps=16, config=config, override=fast, out=out)


@pytest.mark.parametrize("text, message", [
    ("runs/does_not_exist", "not a run directory or exported policy file"),
    ("sac", "choose from osc, gravity"),
])
def test_eval_names_what_a_policy_can_be(text, message):
    with pytest.raises(ValueError, match=message):
        cli.evaluate("harvest", policy=(text,), episodes=2)


def test_eval_of_a_run_without_export_says_how_to_export(tmp_path):
    RunDir(tmp_path).write_spec(spec_of("ppo", PPO_SMALL))
    with pytest.raises(FileNotFoundError, match="mjx-harvest export"):
        cli.evaluate("harvest", policy=(str(tmp_path),), episodes=2)
