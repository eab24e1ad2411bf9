"""Harvest env physics throughput against raw ``mjx.step`` of the same model.

For each batch size: one compiled program runs one agent step of the env (``--physics-steps``
physics steps, each with the OSC, torque clipping, contact check and energy); the baseline runs
as many raw ``mjx.step`` calls of the same model replaying the torques the OSC applied, so
that both integrate the same motion (MJX's constraint solver works harder on a moving arm
than on a still one); a third program holds the arm still with the torques at g(q0), for
scale. ``--all-pairs`` also times the env with MJX's broad phase off (``broad_phase_pairs``
-1: every candidate pair goes to the narrow phase) against the task's default. Compile times
are those of the env step and of the raw replay. All are timed after warm-up (median of
``--repeats``); compile times are measured separately. Prints a table and
writes ``benchmarks/results/harvest_speed.json`` after every batch size, so a run cut short
keeps what it measured.

    python benchmarks/harvest_speed.py --batches 1024 4096 16384 65536
"""

import functools
import statistics
import time
from pathlib import Path

import mjx_harvest  # noqa: F401  (sets the XLA flags before jax starts)
import jax
import jax.numpy as jnp
import tyro
from mujoco import mjx
from rich.console import Console
from rich.table import Table

from mjx_harvest.control import gravity_torque
from mjx_harvest.provenance import provenance, write_json
from mjx_harvest.wrappers import Batched


def _timed(fn, *args, repeats: int) -> tuple[float, float]:
    """(compile seconds, median run seconds) of ``jax.jit(fn)(*args)``."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    jax.block_until_ready(compiled(*args))  # warm-up
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        runs.append(time.perf_counter() - start)
    return compile_s, statistics.median(runs)


def osc_torques(env, n: int, state) -> jax.Array:
    """[n, batch, nv] torques the OSC applies over ``n`` physics steps from ``state``."""
    step = jax.vmap(env._physics_step, in_axes=(0, 0, None, None))
    zero_null = jnp.zeros(env.model.nv)

    def body(data, _):
        return step(data, state.info["fruit_pos"], zero_null, env.default_params())

    return jax.lax.scan(body, state.data, None, n)[1]


def _env_step_timed(batch: int, physics_steps: int, repeats: int, **config) -> tuple[float, float, object, object]:
    """(compile s, run s, env, reset state) of one env step of ``batch`` envs of ``physics_steps``."""
    env = mjx_harvest.make("harvest", control_dt_s=physics_steps * 0.001, **config)
    batched = Batched(env, batch)
    state = jax.jit(batched.reset)(jax.random.PRNGKey(0))
    action = jnp.zeros((batch, env.action_size))
    return *_timed(batched.step, state, action, repeats=repeats), env, state


def measure(batch: int, repeats: int, physics_steps: int, still: bool, all_pairs: bool) -> dict:
    """One row: raw and env physics steps per second at ``batch`` envs, ``physics_steps`` per call."""
    env_compile_s, env_s, env, state = _env_step_timed(batch, physics_steps, repeats)
    n = env.substeps
    model = env.model

    step = jax.vmap(mjx.step, in_axes=(None, 0))

    def raw_still(data):
        ctrl = jax.vmap(gravity_torque, in_axes=(None, 0))(model, data)
        return jax.lax.scan(lambda d, _: (step(model, d.replace(ctrl=ctrl)), None), data, None, n)[0]

    def raw_replay(data, torques):
        return jax.lax.scan(lambda d, tau: (step(model, d.replace(ctrl=tau)), None), data, torques)[0]

    torques = jax.jit(functools.partial(osc_torques, env, n))(state)
    raw_compile_s, raw_s = _timed(raw_replay, state.data, torques, repeats=repeats)
    still_s = _timed(raw_still, state.data, repeats=repeats)[1] if still else None
    all_pairs_s = _env_step_timed(batch, physics_steps, repeats, broad_phase_pairs=-1)[1] if all_pairs else None
    return {
        "batch": batch,
        "raw_mjx_steps_per_s": batch * n / raw_s,
        "env_physics_steps_per_s": batch * n / env_s,
        "raw_still_steps_per_s": batch * n / still_s if still_s else None,
        "env_all_pairs_steps_per_s": batch * n / all_pairs_s if all_pairs_s else None,
        "broad_phase_speedup": all_pairs_s / env_s if all_pairs_s else None,
        "broad_phase_pairs": env.config.broad_phase_pairs,
        "env_over_raw": raw_s / env_s,
        "compile_s": env_compile_s,
        "raw_compile_s": raw_compile_s,
    }


def main(batches: tuple[int, ...] = (1024, 4096, 16384, 65536), repeats: int = 3, physics_steps: int = 100,
         still: bool = True, all_pairs: bool = False, out: Path = Path("benchmarks/results/harvest_speed.json")) -> None:
    """Measures every batch size in ``batches`` and writes the JSON after each.

    ``physics_steps`` per timed call (the env's agent period is set to match; 500 in the
    task's default) keeps the largest batches within a few seconds a call. ``--no-still``
    skips the still-arm program (one compilation less per batch); ``--all-pairs`` adds the env
    without the broad phase (one more).
    """
    console = Console()
    rows = []
    for batch in batches:
        rows.append(measure(batch, repeats, physics_steps, still, all_pairs))
        console.print(rows[-1])
        write_json(out, {**provenance(), "physics_steps_per_call": physics_steps, "rows": rows})
    table = Table(title=f"harvest physics steps/s ({provenance()['device']})")
    for col in ("batch", "raw mjx.step/s", "raw, arm still", "env step/s", "env/raw", "all pairs/s", "broad phase",
                "compile s"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(str(r["batch"]), f"{r['raw_mjx_steps_per_s']:,.0f}", f"{r['raw_still_steps_per_s'] or float('nan'):,.0f}",
                      f"{r['env_physics_steps_per_s']:,.0f}",
                      f"{r['env_over_raw']:.0%}", f"{r['env_all_pairs_steps_per_s'] or float('nan'):,.0f}",
                      f"{r['broad_phase_speedup'] or float('nan'):.2f}x", f"{r['compile_s']:.1f}")
    console.print(table)


if __name__ == "__main__":
    tyro.cli(main)
