"""Near misses: how many of the layouts a trained harvest policy fails a small nudge harvests.

The policy (what ``mjx-harvest eval --policy`` takes: a run directory, an exported policy
or a baseline name) first plays ``--episodes`` layouts deterministically, the layouts
``mjx-harvest eval harvest --episodes N --seed S`` plays. Each layout it fails is then
played ``--trials`` more times with Gaussian noise of each of the ``--noise-stds`` added
to every action (in the [-1, 1] action units; clipped), a new draw per agent step and
trial. A failed layout that at least one nudged trial harvests is a near miss: a harvest
without collision exists close to the policy's own path, so a better policy of the same
observation could take it. A layout no trial harvests may still be harvestable from far
off that path; the count is a lower bound on what is reachable.

With the task's default action scales a nudge of 0.25 moves ``x_desired`` by 6 cm and
``tau_null`` by a quarter of its range per decision. Prints a table and writes
``benchmarks/results/harvest_near_misses.json``.

Each std's pass also plays the nudged policy itself once on every layout (``nudged_policy``:
the harvest table's fields), to tell whether the noise that rescues failures costs more
harvests elsewhere than it gains. ``--nudge-after-s T`` adds the noise only from T seconds
into the episode on (to the nearest agent step), so that the layouts the policy harvests
sooner play as without it: noise for a policy that has not harvested by then, held.
``--nudge-dims target`` or ``null`` adds it to ``x_desired`` or to ``tau_null`` alone: the
hand's target or the arm's posture.

    python benchmarks/harvest_near_misses.py --policy runs/harvest_ppo --episodes 128
"""

from pathlib import Path

import mjx_harvest  # noqa: F401  (sets the XLA flags before jax starts)
import jax
import jax.numpy as jnp
import numpy as np
import tyro
from rich.console import Console
from rich.table import Table

from mjx_harvest.envs import harvest_table
from mjx_harvest.evaluate import evaluate_layouts
from mjx_harvest.nudge import NudgeDims, make_nudge, nudged
from mjx_harvest.policies import resolve
from mjx_harvest.provenance import provenance, write_json


def summarise_nudges(trials: dict, failed: np.ndarray, num_trials: int, episodes: int) -> dict:
    """``trials``: totals [failed * num_trials] of a nudged pass, ``num_trials`` consecutive
    ones per failed layout, of ``episodes`` layouts in all."""
    harvested = (np.asarray(trials["success"]) > 0).reshape(len(failed), num_trials)
    collided = (np.asarray(trials["collision"]) > 0).reshape(len(failed), num_trials)
    rescued = int(harvested.any(axis=1).sum())
    return {
        "trials_harvested": harvested.sum(axis=1).tolist(),
        "trials_collided": collided.sum(axis=1).tolist(),
        "nudged_success_rate_on_failed": float(harvested.mean()) if harvested.size else 0.0,
        "near_misses": rescued,
        "best_of_trials_success_rate": (episodes - len(failed) + rescued) / episodes,
    }


def any_nudge(passes: dict, episodes: int) -> dict:
    """Over all passes (``summarise_nudges`` rows of the same failed layouts): the failed
    layouts some trial of some std harvested, and the success rate counting them."""
    harvested = np.array([p["trials_harvested"] for p in passes.values()])  # [stds, failed]
    rescued = int((harvested.sum(axis=0) > 0).sum())
    return {"near_misses_any_std": rescued,
            "best_of_all_trials_success_rate": (episodes - harvested.shape[1] + rescued) / episodes}


def main(policy: str, episodes: int = 128, trials: int = 32, noise_stds: tuple[float, ...] = (0.1, 0.25, 0.5),
         nudge_after_s: float = 0.0, nudge_dims: NudgeDims = "all", seed: int = 0,
         out: Path = Path("benchmarks/results/harvest_near_misses.json")) -> None:
    """Plays the policy on ``episodes`` layouts, then its failures ``trials`` times nudged.

    Args:
      policy: a harvest run directory (its policy.jaxexport), an exported policy file or a
        baseline name (osc, gravity).
      episodes: layouts of the deterministic pass.
      trials: nudged trials per failed layout.
      noise_stds: the nudges' standard deviations in action units (actions lie in [-1, 1]),
        a nudged pass each.
      nudge_after_s: the episode time [s] from which on the noise is added (0: every step).
      nudge_dims: which action components get the noise: all, target (x_desired) or null
        (tau_null; needs a policy of the task with null-space torques).
      seed: PRNG seed of the layouts (as eval's --seed).
      out: the results JSON.
    """
    if episodes < 1 or trials < 1 or not noise_stds or min(noise_stds) < 0:
        raise SystemExit(f"--episodes and --trials must be >= 1 and --noise-stds >= 0, got {episodes}, {trials} "
                         f"and {noise_stds}")
    try:
        choice = resolve("harvest", policy, mjx_harvest.make("harvest"))
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(str(error)) from error
    env = mjx_harvest.make("harvest", **choice.task_config)
    try:
        nudge = make_nudge("harvest", env.config, env.action_size, after_s=nudge_after_s, dims=nudge_dims)
    except ValueError as error:
        raise SystemExit(str(error)) from error
    params = env.default_params().replace(**choice.param_overrides)
    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    console = Console()
    with console.status(f"deterministic pass: {episodes} layouts"):
        first = jax.device_get(jax.jit(lambda k: evaluate_layouts(env, choice.policy, k, params))(keys))
    failed = np.flatnonzero(np.asarray(first["success"]) <= 0)
    repeats = jnp.repeat(keys[failed], trials, axis=0)
    play = jax.jit(lambda k, std: evaluate_layouts(
        env, nudged(choice.policy, std, nudge.after_steps, nudge.mask), k, params))
    passes = {}
    for std in noise_stds:
        with console.status(f"nudged pass, std {std}: {len(failed)} failed layouts x {trials} trials"):
            totals = jax.device_get(play(repeats, std)) if len(failed) else {"success": [], "collision": []}
        with console.status(f"the nudged policy, std {std}: {episodes} layouts once each"):
            every = harvest_table.summarise(jax.device_get(play(keys, std)))
        passes[str(std)] = {**summarise_nudges(totals, failed, trials, episodes), "nudged_policy": every}
    summary = {"deterministic": harvest_table.summarise(first), "failed_layouts": failed.tolist(),
               "nudged_by_std": passes, **any_nudge(passes, episodes)}
    write_json(out, {**provenance(), "policy": policy, "episodes": episodes, "trials": trials, "seed": seed,
                     "nudge_after_steps": int(nudge.after_steps), "nudge_dims": nudge_dims, **summary})
    _print(console, summary, episodes, trials)


def _print(console: Console, summary: dict, episodes: int, trials: int) -> None:
    passes = summary["nudged_by_std"]
    table = Table(title=f"harvest near misses: trials of {trials} harvested / collided, per nudge std")
    table.add_column("layout", justify="right")
    for std in passes:
        table.add_column(f"std {std}", justify="right")
    for i, layout in enumerate(summary["failed_layouts"]):
        table.add_row(str(layout), *(f"{p['trials_harvested'][i]} / {p['trials_collided'][i]}" for p in passes.values()))
    console.print(table)
    console.print(f"deterministic: {summary['deterministic']['success_rate']:.1%} of {episodes} layouts")
    failed = len(summary["failed_layouts"])
    for std, p in passes.items():
        every = p["nudged_policy"]
        console.print(f"std {std}: near misses {p['near_misses']} of {failed} failed; "
                      f"best of {trials} trials {p['best_of_trials_success_rate']:.1%}; the nudged policy on every "
                      f"layout once: success {every['success_rate']:.1%}, collisions {every['collision_rate']:.1%}, "
                      f"{every['energy_j']:.1f} J, {every['time_s']:.2f} s")
    console.print(f"any std: near misses {summary['near_misses_any_std']} of {failed} failed; "
                  f"best of {trials * len(passes)} trials {summary['best_of_all_trials_success_rate']:.1%}")


if __name__ == "__main__":
    tyro.cli(main)
