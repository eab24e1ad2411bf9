"""Scripted approaches from 14 directions on the same layouts: what moving the hand alone achieves.

Each approach is ``harvest_baselines.approach_policy``: for the first ``--approach-steps``
agent steps the OSC aims at the fruit plus ``target_offset_m`` (0.25 m) along one direction,
then at the fruit, with no null-space torque. The directions are the six axes and the eight
corner diagonals of the world frame (unit length), plus none (the ``osc`` baseline). All
run on the same ``--episodes`` layouts (one PRNG key), so per layout we know which
directions harvest it.

- A plan that does not see the branches and leaves (the paper's observation) can still
  pick one direction for every layout: the best single direction's success rate.
- A plan that sees them can pick per layout: the share of layouts that at least one
  direction harvests.

Both are what moving the hand alone achieves, with the arm in the posture the OSC's zero
null-space torque leaves it; a learner that also sets ``tau_null`` can do better (the
PPO row of ``harvest_table.json`` does), so neither bounds the task from above. The
collision kinds show where the arm meets the canopy.

Episodes are cut to ``--episode-s`` (4 s; an approach takes about 2). Prints a table and
writes ``benchmarks/results/harvest_approaches.json``.

    python benchmarks/harvest_approaches.py --episodes 128
"""

import itertools
from pathlib import Path

import mjx_harvest  # noqa: F401  (sets the XLA flags before jax starts)
import jax
import jax.numpy as jnp
import numpy as np
import tyro
from rich.console import Console
from rich.progress import track
from rich.table import Table

from mjx_harvest.envs import harvest_table
from mjx_harvest.envs.harvest_baselines import approach_policy
from mjx_harvest.envs.harvest_scene import COLLISION_KINDS
from mjx_harvest.evaluate import make_evaluate
from mjx_harvest.provenance import provenance, write_json


def directions() -> tuple[list[str], np.ndarray]:
    """Labels and [15, 3] unit offsets: none, the six axes, the eight corner diagonals."""
    axes = [np.eye(3)[i] * s for i in range(3) for s in (-1, 1)]
    corners = [np.array(c) / np.sqrt(3) for c in itertools.product((-1, 1), repeat=3)]
    vectors = [np.zeros(3), *axes, *corners]
    labels = ["none (osc)"] + ["".join(f"{'+' if v > 0 else '-'}{n}" for v, n in zip(d, "xyz") if v != 0)
                               for d in vectors[1:]]
    return labels, np.stack(vectors)


def make_run(env, episodes: int, approach_steps: int, key: jax.Array):
    """A jitted ``run(offsets [G, 3]) -> {metric: [G, episodes]}`` per-episode totals, every
    offset on the same layouts."""

    def one(offset):
        return make_evaluate(env, approach_policy(env.action_size, offset, approach_steps), episodes)(key)

    return jax.jit(jax.vmap(one))


def summarise(labels: list[str], offsets: np.ndarray, totals: dict[str, np.ndarray]) -> dict:
    """Per-direction rows (``harvest_table``'s) and the blind (best single direction) and
    seeing (any) shares; ``totals`` holds [directions, episodes] per metric."""
    rows = [{"direction": label, "offset": offsets[i].round(4).tolist(),
             **harvest_table.summarise({k: v[i] for k, v in totals.items()})} for i, label in enumerate(labels)]
    best = int(np.argmax([r["success_rate"] for r in rows]))
    return {"rows": rows, "best_direction": labels[best], "best_direction_success_rate": rows[best]["success_rate"],
            "any_direction_success_rate": float((totals["success"].max(axis=0) > 0).mean())}


def main(episodes: int = 128, approach_steps: int = 2, episode_s: float = 4.0, group: int = 5, seed: int = 0,
         out: Path = Path("benchmarks/results/harvest_approaches.json")) -> None:
    """Runs every direction on the same ``episodes`` layouts, ``group`` directions per call
    of one compiled program, and writes the JSON.

    Args:
      episodes: layouts, each run once per direction.
      approach_steps: agent steps (0.5 s each) aimed beside the fruit before going in.
      episode_s: episode length [s].
      group: directions per call (15 must divide into whole groups).
      seed: PRNG seed of the layouts.
      out: the results JSON.
    """
    labels, offsets = directions()
    if len(offsets) % group:
        raise SystemExit(f"--group must divide the {len(offsets)} directions, got {group}")
    env = mjx_harvest.make("harvest", episode_s=episode_s)
    run = make_run(env, episodes, approach_steps, jax.random.PRNGKey(seed))
    parts = [jax.device_get(run(jnp.asarray(offsets[i:i + group], jnp.float32)))
             for i in track(range(0, len(offsets), group), description="directions")]
    totals = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    summary = summarise(labels, offsets, totals)
    write_json(out, {**provenance(), "episodes": episodes, "approach_steps": approach_steps,
                     "episode_s": episode_s, "seed": seed, **summary})
    _print(summary, episodes)


def _print(summary: dict, episodes: int) -> None:
    table = Table(title=f"harvest: scripted approaches on the same {episodes} layouts")
    for col in ("direction", "success", "collision", *COLLISION_KINDS, "time s"):
        table.add_column(col, justify="right")
    for r in summary["rows"]:
        kinds = [f"{r['collision_rate_by_kind'][k]:.1%}" for k in COLLISION_KINDS]
        table.add_row(r["direction"], f"{r['success_rate']:.1%}", f"{r['collision_rate']:.1%}", *kinds,
                      f"{r['time_s']:.2f}")
    console = Console()
    console.print(table)
    console.print(f"best single direction ({summary['best_direction']}): {summary['best_direction_success_rate']:.1%}; "
                  f"harvested by at least one direction: {summary['any_direction_success_rate']:.1%}")


if __name__ == "__main__":
    tyro.cli(main)
