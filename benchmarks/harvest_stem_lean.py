"""Which stems the harvest policies touch: the touch rate by how far each layout's stem leans
towards the arm's start, read from ``benchmarks/harvest_failures.py`` results.

The stem rises from the top of the fruit, tilted at random per layout (``harvest_scene``); a
blind policy (the paper's observation) does not see which way. The arm starts in nearly the
same pose on every layout, so the way in from the start to the fruit is fixed by the fruit
alone. The stem's lean is the angle [deg] between the stem's direction and the direction
from the fruit's centre to the tool point at the start of the episode (the reset's
``failure_record`` ``stem_cos``): 0 where the stem points straight at the arm's start, so
that the straight way in runs down it, 90 where it stands across that way.

For each results file (``harvest_failures.py --out``; no policy is played again, so a GPU
policy's results are read on any machine): the layouts it played (its seed, episode count
and task config) are reset again, their stems checked against the ones the file recorded
(``stem_touches``' tilts), and the touched layouts counted per band of ``LEAN_BANDS_DEG``.
Prints a table (a row per band, a column per file) and writes
``benchmarks/results/harvest_stem_lean.json``.

    python benchmarks/harvest_stem_lean.py --failures benchmarks/results/harvest_failures_soft_leaves_s0.json
"""

import functools
import json
from pathlib import Path

import mjx_harvest  # noqa: F401  (sets the XLA flags before jax starts)
import jax
import numpy as np
import tyro
from rich.console import Console
from rich.table import Table

from harvest_failures import failure_record, touch_rate_by_band
from mjx_harvest.provenance import provenance, write_json
from mjx_harvest.wrappers import Batched

LEAN_BANDS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 90.0, 180.0)


def start_stems(task_config: dict, seed: int, episodes: int) -> dict[str, np.ndarray]:
    """The stems of the ``episodes`` layouts that ``harvest_failures.py --seed seed`` plays in
    ``task_config``: per layout [episodes] the lean towards the arm's start (``lean_deg``,
    deg) and the tilt from the vertical (``tilt_rad``, rad), at the reset."""
    env = mjx_harvest.make("harvest", **task_config)
    state = jax.jit(Batched(env, episodes).reset)(jax.random.PRNGKey(seed), env.default_params())
    record = jax.device_get(failure_record(env)(state))
    return {"lean_deg": np.degrees(np.arccos(np.clip(record["stem_cos"], -1.0, 1.0))),
            "tilt_rad": np.asarray(record["stem_tilt_rad"])}


@functools.cache
def _stems_of(task_config_json: str, seed: int, episodes: int) -> dict[str, np.ndarray]:
    """``start_stems``, once per task config (as sorted JSON), seed and episode count."""
    return start_stems(json.loads(task_config_json), seed, episodes)


def touched_layouts(stem_touches: dict, tilt_rad: np.ndarray, source: str) -> np.ndarray:
    """[episodes] bool: the layouts ``stem_touches`` (``harvest_failures``' summary) lists as
    touched. Raises ValueError naming ``source`` where a listed layout's tilt is not the
    reset's (``tilt_rad`` [episodes]): the layouts are not the ones the file played."""
    rows = stem_touches["layouts"]
    index = np.array([row["layout"] for row in rows], dtype=int)
    recorded = np.array([row["stem_tilt_rad"] for row in rows])
    if len(tilt_rad) != stem_touches["episodes"] or not np.allclose(tilt_rad[index], recorded, atol=1e-4):
        raise ValueError(f"{source}: the reset layouts' stems are not the ones it recorded; was it written by "
                         "another version of the harvest task? Run harvest_failures.py on it again")
    touched = np.zeros(len(tilt_rad), dtype=bool)
    touched[index] = True
    return touched


def lean_summary(path: Path) -> dict:
    """One ``harvest_failures.py`` results file: its policy, success and collision rates, and
    the touch rate per band of lean (``by_lean``)."""
    result = json.loads(path.read_text())
    if "stem_touches" not in result:
        raise SystemExit(f"{path} has no stem_touches: it was written before harvest_failures.py recorded them; "
                         "run harvest_failures.py on its policy again")
    stems = _stems_of(json.dumps(result["task_config"], sort_keys=True), result["seed"], result["episodes"])
    touched = touched_layouts(result["stem_touches"], stems["tilt_rad"], str(path))
    return {"failures": str(path), "policy": result["policy"], "success_rate": result["deterministic"]["success_rate"],
            "collision_rate": result["deterministic"]["collision_rate"], "touched": int(touched.sum()),
            "by_lean": touch_rate_by_band(touched, stems["lean_deg"], LEAN_BANDS_DEG, "lean_deg")}


def main(failures: tuple[Path, ...], out: Path = Path("benchmarks/results/harvest_stem_lean.json")) -> None:
    """Counts each results file's stem touches by the stem's lean towards the arm's start.

    Args:
      failures: ``harvest_failures.py`` results files (JSON with ``stem_touches``).
      out: the results JSON.
    """
    try:
        summaries = [lean_summary(path) for path in failures]
    except (FileNotFoundError, ValueError) as error:
        raise SystemExit(str(error)) from error
    write_json(out, {**provenance(), "lean_bands_deg": list(LEAN_BANDS_DEG), "results": summaries})
    _print(Console(), summaries)
    print(f"wrote {out}")


def _print(console: Console, summaries: list[dict]) -> None:
    """A row per band of lean, a column per results file (its name less harvest_failures_):
    the share of the band's layouts touched, with the band's layouts in a column of their
    own where every file played the same ones."""
    counts = [[band["layouts"] for band in s["by_lean"]] for s in summaries]
    shared = all(c == counts[0] for c in counts)
    table = Table(title="harvest stem touches by the stem's lean towards the arm's start")
    table.add_column("lean deg")
    if shared:
        table.add_column("layouts", justify="right")
    for summary in summaries:
        name = Path(summary["failures"]).stem.removeprefix("harvest_failures_")
        table.add_column(f"{name}\n{summary['touched']} touched", justify="right")
    for i, band in enumerate(summaries[0]["by_lean"]):
        cells = [s["by_lean"][i] for s in summaries]
        rates = ["-" if c["touch_rate"] is None else f"{c['touch_rate']:.1%}" + ("" if shared else f" of {c['layouts']}")
                 for c in cells]
        table.add_row(f"{band['lean_deg'][0]:.0f}-{band['lean_deg'][1]:.0f}", *([str(band["layouts"])] if shared else []),
                      *rates)
    console.print(table)


if __name__ == "__main__":
    tyro.cli(main)
