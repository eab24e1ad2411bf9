"""The harvest results table: our rows beside the paper's Table I, printed and as JSON."""

import json
from pathlib import Path

import jax
import numpy as np
from rich.console import Console
from rich.table import Table

from mjx_harvest.provenance import provenance, write_json

# The paper's Table I: score, energy [J], time [s], success rate, collision rate.
PAPER_TABLE_I = {
    "osc": {"score": -2.561, "energy_j": 47.874, "time_s": 7.735, "success_rate": 0.64, "collision_rate": 0.02},
    "osc_rl": {"score": -0.517, "energy_j": 31.474, "time_s": 5.705, "success_rate": 0.98, "collision_rate": 0.0},
    "osc_rl_no_null": {"score": -1.641, "energy_j": 40.365, "time_s": 6.268, "success_rate": 0.86,
                       "collision_rate": 0.08},
    "gravity": {"score": -3.0, "energy_j": 0.0, "time_s": None, "success_rate": 0.0, "collision_rate": 0.0},
}
COLUMNS = (("score", "Score", "{:.3f}"), ("energy_j", "Energy [J]", "{:.1f}"), ("time_s", "Time [s]", "{:.2f}"),
           ("success_rate", "Success", "{:.1%}"), ("collision_rate", "Collision", "{:.1%}"))


def summarise(totals: dict[str, jax.Array]) -> dict[str, float]:
    """A table row from per-episode totals (``make_evaluate``'s output)."""
    t = {k: np.asarray(v, dtype=np.float64) for k, v in totals.items()}
    return {
        "score": float(t["score"].mean()),
        "score_std": float(t["score"].std()),
        "energy_j": float(t["energy_j"].mean()),
        "time_s": float(t["time_s"].mean()),
        "success_rate": float((t["success"] > 0).mean()),
        "collision_rate": float((t["collision"] > 0).mean()),
        "nan_action_episodes": int((t["nan_action"] > 0).sum()),
        "episodes": int(t["score"].size),
    }


def _cell(row: dict | None, key: str, fmt: str) -> str:
    value = None if row is None else row.get(key)
    return "-" if value is None else fmt.format(value)


def print_table(rows: dict[str, dict], console: Console | None = None) -> None:
    """Prints our rows, each beside the paper's row of the same name."""
    table = Table(title="harvest: ours vs. the paper's Table I")
    table.add_column("Method")
    table.add_column("Source")
    for _, title, _ in COLUMNS:
        table.add_column(title, justify="right")
    for name, row in rows.items():
        table.add_row(name, "ours", *(_cell(row, k, f) for k, _, f in COLUMNS))
        if name in PAPER_TABLE_I:
            table.add_row("", "paper", *(_cell(PAPER_TABLE_I[name], k, f) for k, _, f in COLUMNS), end_section=True)
    (console or Console()).print(table)


def update_results(path: Path, rows: dict[str, dict], episodes: int, training: dict[str, dict] | None = None) -> dict:
    """Writes ``rows`` into the results JSON at ``path``, keeping rows of other methods.

    Each row carries its own provenance; the top level names this run's. ``training``
    (row name -> algo, wall_clock_s, env_steps, seeds) goes under ``"training"``.
    """
    meta = provenance()
    previous = json.loads(path.read_text()) if path.exists() else {}
    merged = {**previous.get("rows", {}), **{k: {**v, **meta} for k, v in rows.items()}}
    payload = {**previous, **meta, "episodes": episodes, "rows": merged, "paper": PAPER_TABLE_I}
    if training:
        payload["training"] = {**previous.get("training", {}), **training}
    write_json(path, payload)
    return payload
