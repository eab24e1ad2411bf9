"""Why a harvest policy fails: for each layout it does not harvest, how it ended, how close
it came and what it was touching.

The policy (what ``mjx-harvest eval --policy`` takes: a run directory, an exported policy or
a baseline name) plays ``--episodes`` layouts deterministically, the layouts ``mjx-harvest
eval harvest --episodes N --seed S`` plays, in the task setting it was trained in (its
``task_config``, with ``--override`` on top). Every agent step records the tool point's
distance to the fruit [m] and the kinds of obstacle the robot is in penetrating contact
with at the step's end, whether the task counts them as collisions or not (a leaf with
``leaves_collide=false`` holds the arm up without being one). Per failed layout: how it
ended (a collision that ended it, or the time limit) and by what (what the collision hit,
or what it was touching at the time limit), its closest distance and its distance at the
end of its last agent step, the share of its agent steps touching a leaf, and whether the
OSC baseline (action 0) harvests that layout in the same setting. Prints a table and writes
``benchmarks/results/harvest_failures.json``.

    python benchmarks/harvest_failures.py --policy runs/harvest_ppo --episodes 128
"""

import dataclasses
from pathlib import Path

import mjx_harvest  # noqa: F401  (sets the XLA flags before jax starts)
import jax
import jax.numpy as jnp
import numpy as np
import tyro
from rich.console import Console
from rich.table import Table

from mjx_harvest.envs import harvest_scene as scene
from mjx_harvest.envs import harvest_table
from mjx_harvest.episode_trace import make_trace
from mjx_harvest.overrides import parse_overrides
from mjx_harvest.policies import resolve
from mjx_harvest.provenance import provenance, write_json

KINDS = ("leaf", "stem", "branch", "floor", "self")  # scene.COLLISION_KINDS, in the order a failure names them


def failure_record(env):
    """The ``make_trace`` record of harvest ``env``: per episode the tool point's distance
    to the fruit [m] and, per kind of ``scene.COLLISION_KINDS``, 1 while touching it."""

    def record(state):
        tool = state.data.site_xpos[:, env.tcp_site]
        touched = jax.vmap(env.touched_kinds)(state.data)  # [episodes, kinds]
        return {"distance_m": jnp.linalg.norm(tool - state.info["fruit_pos"], axis=-1),
                **{f"touching_{kind}": touched[:, i] for i, kind in enumerate(scene.COLLISION_KINDS)}}

    return record


def last_values(values: np.ndarray) -> np.ndarray:
    """[episodes] each column's last non-NaN entry of ``values`` [steps, episodes]."""
    last = np.sum(~np.isnan(values), axis=0) - 1
    return values[last, np.arange(values.shape[1])]


def episode_totals(trace: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``make_evaluate``'s per-episode totals [episodes] from a trace of whole episodes:
    ``score`` the summed reward, every other entry summed."""
    totals = {k: np.nansum(v, axis=0) for k, v in trace.items()}
    return {"score": totals.pop("reward"), **totals}


def layout_outcomes(trace: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per episode [episodes] of a ``make_trace`` trace with ``failure_record``: harvested
    and collided (bool), the closest and last distance [m], the share of its agent steps
    touching a leaf, and per kind of ``KINDS`` whether its collision (``hit_``) was one and
    whether it touched one at its end (``end_``)."""
    outcome = {"harvested": np.nansum(trace["success"], axis=0) > 0,
               "collided": np.nansum(trace["collision"], axis=0) > 0,
               "closest_m": np.nanmin(trace["distance_m"], axis=0),
               "last_m": last_values(trace["distance_m"]),
               "leaf_share": np.nanmean(trace["touching_leaf"], axis=0)}
    for kind in KINDS:
        outcome[f"hit_{kind}"] = np.nansum(trace[f"collision_{kind}"], axis=0) > 0
        outcome[f"end_{kind}"] = last_values(trace[f"touching_{kind}"]) > 0
    return outcome


def summarise_failures(outcome: dict[str, np.ndarray], osc_harvested: np.ndarray, end_on_collision: bool) -> dict:
    """The failed layouts of ``outcome`` (``layout_outcomes``) counted by how they ended and
    by what: the first of ``KINDS`` its collision hit where one ended it, else the first it
    touched at the time limit (or nothing); with their distances and how many the OSC
    (``osc_harvested`` [episodes]) harvests."""
    failed = np.flatnonzero(~outcome["harvested"])
    ended_by_collision = outcome["collided"][failed] & end_on_collision
    held_by = [next((k for k in KINDS if outcome[f"{'hit' if by_collision else 'end'}_{k}"][i]), "nothing")
               for i, by_collision in zip(failed, ended_by_collision)]
    layouts = [{"layout": int(i), "ended_by": "collision" if by_collision else "time_limit", "by": held,
                "closest_m": float(outcome["closest_m"][i]), "last_m": float(outcome["last_m"][i]),
                "leaf_share": float(outcome["leaf_share"][i]), "osc_harvests": bool(osc_harvested[i])}
               for i, by_collision, held in zip(failed, ended_by_collision, held_by)]
    return {"episodes": int(outcome["harvested"].size), "failed": len(failed),
            "ended_by": {"collision": int(ended_by_collision.sum()), "time_limit": int((~ended_by_collision).sum())},
            "by": {k: held_by.count(k) for k in (*KINDS, "nothing")},
            "last_m_median": float(np.median(outcome["last_m"][failed])) if len(failed) else None,
            "closest_m_median": float(np.median(outcome["closest_m"][failed])) if len(failed) else None,
            "osc_harvests_failed": int(osc_harvested[failed].sum()), "layouts": layouts}


def main(policy: str, episodes: int = 128, seed: int = 0, override: tuple[str, ...] = (),
         out: Path = Path("benchmarks/results/harvest_failures.json")) -> None:
    """Plays the policy and the OSC on ``episodes`` layouts; describes the policy's failures.

    Args:
      policy: a harvest run directory (its policy.jaxexport), an exported policy file or a
        baseline name (osc, gravity).
      episodes: layouts to play.
      seed: PRNG seed of the layouts (as eval's --seed).
      override: task config overrides as key=value on top of the policy's own setting.
      out: the results JSON.
    """
    if episodes < 1:
        raise SystemExit(f"--episodes must be >= 1, got {episodes}")
    try:
        choice = resolve("harvest", policy, mjx_harvest.make("harvest"))
        env = mjx_harvest.make("harvest", **{**choice.task_config, **parse_overrides(override)})
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(str(error)) from error
    osc = resolve("harvest", "osc", env)
    key = jax.random.PRNGKey(seed)
    console = Console()
    traces = {}
    for name, played in (("policy", choice), ("osc", osc)):
        params = env.default_params().replace(**played.param_overrides)
        trace = jax.jit(make_trace(env, played.policy, episodes, env.episode_length, failure_record(env)))
        with console.status(f"playing {played.name} on {episodes} layouts"):
            traces[name] = jax.device_get(trace(key, params))
    outcome = layout_outcomes(traces["policy"])
    osc_harvested = layout_outcomes(traces["osc"])["harvested"]
    summary = summarise_failures(outcome, osc_harvested, env.config.end_on_collision)
    deterministic = harvest_table.summarise(episode_totals(traces["policy"]))
    write_json(out, {**provenance(), "policy": policy, "task_config": dataclasses.asdict(env.config), "seed": seed,
                     "harvest_radius_m": float(env.default_params().harvest_radius_m),
                     "deterministic": deterministic, "osc_success_rate": float(osc_harvested.mean()), **summary})
    _print(console, summary, deterministic["success_rate"])
    console.print(f"wrote {out}")


def _print(console: Console, summary: dict, success_rate: float) -> None:
    table = Table(title=f"harvest failures: {summary['failed']} of {summary['episodes']} layouts "
                        f"({success_rate:.1%} harvested)")
    for col in ("layout", "ended by", "hit / touching at the end", "closest m", "last m", "leaf share", "osc harvests"):
        table.add_column(col, justify="right")
    for row in summary["layouts"]:
        table.add_row(str(row["layout"]), row["ended_by"], row["by"], f"{row['closest_m']:.3f}",
                      f"{row['last_m']:.3f}", f"{row['leaf_share']:.0%}", "yes" if row["osc_harvests"] else "no")
    console.print(table)
    console.print(f"ended by: {summary['ended_by']}; hit or touching at the end: {summary['by']}; "
                  f"the OSC harvests {summary['osc_harvests_failed']} of them")


if __name__ == "__main__":
    tyro.cli(main)
