"""A task's results table: our rows beside the paper's, printed and merged into a JSON file.

Each task with an evaluation table gives a ``ResultsTable``: how to turn per-episode
totals (``evaluate.make_evaluate``'s output) into a row, which columns to print and the
paper's rows of the same names. A row's ``KEY_se`` is the standard error of its ``KEY`` over
the episodes; the printed table shows it beside the value.
"""

import json
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import numpy as np
from rich.console import Console
from rich.table import Table

from mjx_harvest.provenance import provenance, write_json

Column = tuple[str, str, str]  # (row key, title, format)


def standard_error(values: np.ndarray) -> float:
    """The standard error of the mean of ``values`` [episodes]: their std over the square
    root of their number; for 0/1 values (a rate p over n episodes) sqrt(p (1 - p) / n)."""
    return float(np.std(values) / np.sqrt(np.size(values)))


def _cell(row: dict | None, key: str, fmt: str) -> str:
    """``row[key]`` formatted, with `` ± `` its standard error ``row[key + '_se']`` where the
    row has one; '-' where it has no value."""
    value = None if row is None else row.get(key)
    if value is None:
        return "-"
    se = row.get(f"{key}_se")
    return fmt.format(value) if se is None else f"{fmt.format(value)} ± {fmt.format(se)}"


def training_cell(training: dict | None) -> str:
    """``training`` (``RunDir.lineage_training``) as e.g. '921,600 steps, 542 s, 2 stages, cut'
    (env steps per seed; cut: stopped before its total); '-' for none."""
    if training is None:
        return "-"
    stages = len(training.get("stages", [])) or 1
    return ", ".join([f"{training['env_steps']:,} steps", f"{training['wall_clock_s']:.0f} s",
                      *([f"{stages} stages"] if stages > 1 else []), *([] if training["finished"] else ["cut"])])


class ResultsTable(NamedTuple):
    """title, columns, ``summarise(totals) -> row`` and the paper's rows by method name."""

    title: str
    columns: tuple[Column, ...]
    summarise: Callable[[dict[str, jax.Array]], dict[str, float]]
    paper: dict[str, dict]

    def print(self, rows: dict[str, dict], console: Console | None = None,
              training: dict[str, dict] | None = None) -> None:
        """Prints our rows, each beside the paper's row of the same name; with ``training``
        (row name -> ``RunDir.lineage_training``), a column of how each trained row was
        trained."""
        training = training or {}
        table = Table(title=self.title)
        table.add_column("Method")
        table.add_column("Source")
        for _, title, _ in self.columns:
            table.add_column(title, justify="right")
        if training:
            table.add_column("Training")
        for name, row in rows.items():
            trained = [training_cell(training.get(name))] if training else []
            table.add_row(name, "ours", *(_cell(row, k, f) for k, _, f in self.columns), *trained)
            if name in self.paper:
                table.add_row("", "paper", *(_cell(self.paper[name], k, f) for k, _, f in self.columns),
                              *([""] if training else []), end_section=True)
        (console or Console()).print(table)

    def update(self, path: Path, rows: dict[str, dict], episodes: int,
               training: dict[str, dict] | None = None) -> dict:
        """Writes ``rows`` into the results JSON at ``path``, keeping rows of other methods.

        Each row carries its own provenance; the top level names this run's. ``training``
        (row name -> algo, wall_clock_s, env_steps, seeds) goes under ``"training"``.
        """
        meta = provenance()
        previous = json.loads(path.read_text()) if path.exists() else {}
        merged = {**previous.get("rows", {}), **{k: {**v, **meta} for k, v in rows.items()}}
        payload = {**previous, **meta, "episodes": episodes, "rows": merged, "paper": self.paper}
        if training:
            payload["training"] = {**previous.get("training", {}), **training}
        write_json(path, payload)
        return payload
