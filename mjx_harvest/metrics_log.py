"""Training metrics on disk: ``metrics.jsonl`` rows and TensorBoard event files.

Each chunk of a K-seed run gives arrays [K] per metric; the log writes one JSON line per
seed, ``{"chunk", "seed", "env_steps", "wall_clock_s", <metric>: value, ...}`` (NaN as
null), and the same scalars to ``tensorboard/seed<K>`` with the env steps as the step.
"""

import json
import math
from pathlib import Path

import numpy as np
from tensorboardX import SummaryWriter


def read_rows(path: Path) -> list[dict]:
    """The rows of a ``metrics.jsonl`` (none if it does not exist)."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _number(value: float) -> float | None:
    return None if math.isnan(value) else value


class MetricsLog:
    """Appends chunk rows to ``metrics.jsonl`` and TensorBoard; ``keep_chunks`` rows survive
    from an earlier (interrupted) run, later ones are dropped so a resume writes them again."""

    def __init__(self, jsonl: Path, tensorboard: Path, seeds: int, keep_chunks: int = 0):
        kept = [r for r in read_rows(jsonl) if r["chunk"] < keep_chunks]
        jsonl.write_text("".join(json.dumps(r) + "\n" for r in kept))
        self._jsonl = jsonl.open("a")
        purge = max((r["env_steps"] for r in kept), default=0) + 1 if kept else None
        self._writers = [SummaryWriter(str(tensorboard / f"seed{k}"), purge_step=purge) for k in range(seeds)]

    def write(self, chunk: int, wall_clock_s: float, row: dict[str, np.ndarray]) -> list[dict]:
        """Logs ``row`` (metric -> [seeds]) of chunk ``chunk``; returns the JSON rows."""
        lines = []
        for seed, writer in enumerate(self._writers):
            values = {k: float(np.asarray(v)[seed]) for k, v in row.items()}
            env_steps = int(values.pop("env_steps"))
            line = {"chunk": chunk, "seed": seed, "env_steps": env_steps, "wall_clock_s": round(wall_clock_s, 3),
                    **{k: _number(v) for k, v in values.items()}}
            for name, value in values.items():
                if not math.isnan(value):
                    writer.add_scalar(name, value, env_steps)
            lines.append(line)
            self._jsonl.write(json.dumps(line) + "\n")
        self._jsonl.flush()
        return lines

    def close(self) -> None:
        self._jsonl.close()
        for writer in self._writers:
            writer.close()
