"""The ``mjx-harvest`` command line (also ``python -m mjx_harvest``).

    mjx-harvest eval harvest --policy osc gravity --episodes 1000
"""

import time
from pathlib import Path
from typing import Annotated

import jax
import tyro
from rich.console import Console
from rich.progress import Progress

from mjx_harvest import registry
from mjx_harvest.compile_cache import enable_compile_cache
from mjx_harvest.envs import harvest_baselines, harvest_table
from mjx_harvest.evaluate import make_evaluate
from mjx_harvest.overrides import parse_overrides

console = Console()

# Per task: the baseline policies ``eval --policy`` knows.
TASK_BASELINES = {"harvest": lambda env: harvest_baselines.baselines(env.action_size)}


def evaluate(
    task: Annotated[str, tyro.conf.Positional],
    policy: tuple[str, ...] = ("osc",),
    episodes: int = 64,
    seed: int = 0,
    override: tuple[str, ...] = (),
    out: Path | None = None,
) -> None:
    """Evaluates baseline policies over batched episodes and prints the results table.

    Args:
      task: registered task name (e.g. harvest).
      policy: one or more baseline names (harvest: osc, gravity).
      episodes: number of episodes, all run side by side in one batch.
      seed: PRNG seed of the episodes' layouts.
      override: task config overrides as key=value (e.g. n_branches=2 kp=50.0).
      out: results JSON to write or update (default benchmarks/results/TASK_table.json).
    """
    if episodes < 1:
        raise SystemExit(f"--episodes must be >= 1, got {episodes}")
    if task not in TASK_BASELINES:
        raise SystemExit(f"task {task!r} has no baselines to evaluate; tasks with baselines: {', '.join(TASK_BASELINES)}")
    env = registry.make(task, **parse_overrides(override))
    known = TASK_BASELINES[task](env)
    unknown = [p for p in policy if p not in known]
    if unknown:
        raise SystemExit(f"unknown policy {', '.join(map(repr, unknown))} for {task}; choose from {', '.join(known)}")
    enable_compile_cache()
    rows = _run_baselines(env, {name: known[name] for name in policy}, episodes, seed)
    harvest_table.print_table(rows, console)
    out = out or Path("benchmarks") / "results" / f"{task}_table.json"
    harvest_table.update_results(out, rows, episodes)
    console.print(f"wrote {out}")


def _run_baselines(env, chosen: dict, episodes: int, seed: int) -> dict[str, dict]:
    """A results row per baseline; baselines that share a policy share its compiled run."""
    rows, compiled = {}, {}
    with Progress(console=console, transient=True) as progress:
        current = {}
        on_step = lambda i: progress.update(current["bar"], completed=int(i))  # noqa: E731
        for name, baseline in chosen.items():
            current["bar"] = progress.add_task(f"{name}: {episodes} episodes", total=env.episode_length)
            key = id(baseline.policy)
            if key not in compiled:
                compiled[key] = jax.jit(make_evaluate(env, baseline.policy, episodes, on_step))
            params = env.default_params().replace(**baseline.param_overrides)
            start = time.perf_counter()
            totals = jax.block_until_ready(compiled[key](jax.random.PRNGKey(seed), params))
            rows[name] = {**harvest_table.summarise(totals), "wall_clock_s": time.perf_counter() - start}
            if rows[name]["nan_action_episodes"]:
                console.print(f"[red]{name}: {rows[name]['nan_action_episodes']} episodes had NaN actions (replaced by 0)")
    return rows


def main() -> None:
    """Entry point of the ``mjx-harvest`` console script."""
    try:
        tyro.extras.subcommand_cli_from_dict({"eval": evaluate}, prog="mjx-harvest")
    except (ValueError, TypeError) as error:
        raise SystemExit(f"error: {error}") from None


if __name__ == "__main__":
    main()
