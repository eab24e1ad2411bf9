"""Why a harvest policy falls short: for each layout it does not harvest, how it ended, how
close it came and what it was touching; for each layout whose episode touches the stem,
when, how close to the fruit, from which side and how tilted that stem was.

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
OSC baseline (action 0) harvests that layout in the same setting.

The stem rises from the top of the fruit, tilted at random per layout up to
``harvest_scene.STEM_TILT_RAD`` about x and y (up to 0.79 rad from the vertical); a blind
policy (the paper's observation) does not see the tilt. Every agent step also records the
cosine between the stem's direction and the tool point's offset from the fruit's centre
(1: on the stem's line above the fruit, 0: level with the fruit across the stem, -1: below
it), and per layout the stem's tilt from the vertical [rad]; the env's ``collision_stem``
metric says when the robot touched it. Per touched layout (``stem_touches``): harvested
or not, the time of the first touch [s] and how many agent steps before its episode's end
it came, the distance and cosine then, the stem's tilt; over all layouts, the touch rate
per band of tilt. Prints tables and writes ``benchmarks/results/harvest_failures.json``.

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
from mjx_harvest.episode_trace import episode_ends, make_trace
from mjx_harvest.overrides import parse_overrides
from mjx_harvest.policies import resolve
from mjx_harvest.provenance import provenance, write_json

KINDS = ("leaf", "stem", "branch", "floor", "self")  # scene.COLLISION_KINDS, in the order a failure names them
TILT_BANDS_RAD = (0.0, 0.25, 0.5, 0.8)
"""Edges of the bands of stem tilt from the vertical [rad] the stem touch rate is counted in."""


def failure_record(env):
    """The ``make_trace`` record of harvest ``env``: per episode the tool point's distance
    to the fruit [m], per kind of ``scene.COLLISION_KINDS`` 1 while touching it, the
    cosine between the stem's direction and the tool point's offset from the fruit, and
    the stem's tilt from the vertical [rad] (mocap body 1 is the stem,
    ``scene.mocap_names``)."""

    def record(state):
        fruit = state.info["fruit_pos"]
        offset = state.data.site_xpos[:, env.tcp_site] - fruit  # [episodes, 3]
        stem = state.data.mocap_pos[:, 1] - fruit
        stem = stem / jnp.linalg.norm(stem, axis=-1, keepdims=True)
        distance = jnp.linalg.norm(offset, axis=-1)
        touched = jax.vmap(env.touched_kinds)(state.data)  # [episodes, kinds]
        return {"distance_m": distance,
                **{f"touching_{kind}": touched[:, i] for i, kind in enumerate(scene.COLLISION_KINDS)},
                "stem_cos": jnp.sum(offset * stem, axis=-1) / jnp.maximum(distance, 1e-9),
                "stem_tilt_rad": jnp.arccos(jnp.clip(stem[:, 2], -1.0, 1.0))}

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


def touch_rate_by_band(touched: np.ndarray, values: np.ndarray, edges: tuple[float, ...], name: str) -> list[dict]:
    """Per band [low, high) of consecutive ``edges``: its layouts and the share of them
    touched (``touched`` [episodes] bool, ``values`` [episodes] in the edges' unit), the
    band written under ``name`` (e.g. tilt_rad)."""
    bands = []
    for low, high in zip(edges[:-1], edges[1:]):
        inside = (values >= low) & (values < high)
        bands.append({name: [low, high], "layouts": int(inside.sum()),
                      "touch_rate": float(touched[inside].mean()) if inside.any() else None})
    return bands


def summarise_stem_touches(trace: dict[str, np.ndarray], control_dt_s: float) -> dict:
    """The layouts of a ``make_trace`` trace with ``failure_record`` [steps, episodes] whose
    episodes touch the stem (``collision_stem``), each with its first touch, and the touch
    rate per band of tilt; ``control_dt_s`` [s] is the agent step."""
    touches = np.nan_to_num(trace["collision_stem"]) > 0
    touched = touches.any(axis=0)
    first = np.argmax(touches, axis=0)
    ends = episode_ends(trace)
    harvested = np.nansum(trace["success"], axis=0) > 0
    tilt = trace["stem_tilt_rad"][0]
    layouts = [{"layout": int(i), "harvested": bool(harvested[i]), "first_touch_s": float((first[i] + 1) * control_dt_s),
                "steps_before_end": int(ends[i] - 1 - first[i]), "distance_m": float(trace["distance_m"][first[i], i]),
                "stem_cos": float(trace["stem_cos"][first[i], i]), "stem_tilt_rad": float(tilt[i])}
               for i in np.flatnonzero(touched)]
    rows = {k: np.array([row[k] for row in layouts]) for k in ("first_touch_s", "distance_m", "stem_cos", "stem_tilt_rad")}
    return {"episodes": int(touched.size), "touched": len(layouts), "touched_harvested": int(harvested[touched].sum()),
            "touched_in_last_step": int(sum(row["steps_before_end"] == 0 for row in layouts)),
            **{f"{k}_median": float(np.median(v)) if len(layouts) else None for k, v in rows.items()},
            "all_stem_tilt_rad_median": float(np.median(tilt)),
            "by_tilt": touch_rate_by_band(touched, tilt, TILT_BANDS_RAD, "tilt_rad"), "layouts": layouts}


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
    touches = summarise_stem_touches(traces["policy"], env.config.control_dt_s)
    deterministic = harvest_table.summarise(episode_totals(traces["policy"]))
    write_json(out, {**provenance(), "policy": policy, "task_config": dataclasses.asdict(env.config), "seed": seed,
                     "harvest_radius_m": float(env.default_params().harvest_radius_m),
                     "deterministic": deterministic, "osc_success_rate": float(osc_harvested.mean()), **summary,
                     "stem_touches": touches})
    _print(console, summary, deterministic["success_rate"])
    _print_stem_touches(console, touches)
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


def _print_stem_touches(console: Console, summary: dict) -> None:
    table = Table(title=f"harvest stem touches: {summary['touched']} of {summary['episodes']} layouts "
                        f"({summary['touched_harvested']} of them harvested)")
    for col in ("layout", "harvested", "first touch s", "steps before end", "distance m", "cos to stem", "tilt rad"):
        table.add_column(col, justify="right")
    for row in summary["layouts"]:
        table.add_row(str(row["layout"]), "yes" if row["harvested"] else "no", f"{row['first_touch_s']:.1f}",
                      str(row["steps_before_end"]), f"{row['distance_m']:.3f}", f"{row['stem_cos']:+.2f}",
                      f"{row['stem_tilt_rad']:.2f}")
    console.print(table)
    bands = "; ".join(f"{b['tilt_rad'][0]:.2f}-{b['tilt_rad'][1]:.2f} rad: {b['layouts']} layouts, "
                      + (f"{b['touch_rate']:.1%} touched" if b["touch_rate"] is not None else "none")
                      for b in summary["by_tilt"])
    console.print(f"touch rate by stem tilt: {bands} (median tilt of all layouts "
                  f"{summary['all_stem_tilt_rad_median']:.2f} rad)")


if __name__ == "__main__":
    tyro.cli(main)
