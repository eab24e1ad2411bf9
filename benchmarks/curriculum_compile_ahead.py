"""What compiling the soft curriculum's sight stage beside its first stage buys.

``experiments/harvest_soft_curriculum.sh`` trains stage A blind, then stage B with sight of
the canopy (``observe_obstacles=true``): B observes more, so its programs are its own, and
unless ``PRECOMPILE=false`` a second process compiles them into the compilation cache
(``mjx-harvest train --compile-only``) while A trains. This script runs the curriculum once
per ``--precompile`` value, each in an empty compilation cache, and reports for each stage
its seconds to compiled (``summary.json``'s ``compile_s``), its env steps and its wall clock
(s, compilation included), and the whole curriculum's seconds from start to end, waits
included. Both stages are cut by their time limits (``--ta``, ``--tb``), so what compiling
ahead buys shows as env steps trained in the same time. Prints a table and writes
``benchmarks/results/curriculum_compile_ahead.json``.

    python benchmarks/curriculum_compile_ahead.py --ta 240 --tb 200 \\
      --train-options="--preset cpu --num-envs 4 --config unroll_length=4 chunk_train_steps=2 hidden=(8,8) eval_episodes=4"
"""

import json
import os
import shlex
import subprocess
import tempfile
import time
from pathlib import Path

import tyro
from rich.console import Console
from rich.table import Table

from fresh_process import fresh_env

CURRICULUM = Path(__file__).resolve().parents[1] / "experiments" / "harvest_soft_curriculum.sh"


def stage_row(run_dir: Path) -> dict:
    """``compile_s``, ``env_steps`` and ``wall_clock_s`` of a finished stage's ``summary.json``;
    SystemExit naming the run where it has none (the stage failed: its log says why)."""
    summary = run_dir / "summary.json"
    if not summary.exists():
        raise SystemExit(f"{run_dir} has no summary.json: the stage did not finish (see {run_dir.parent}/log)")
    data = json.loads(summary.read_text())
    return {key: data[key] for key in ("compile_s", "env_steps", "wall_clock_s")}


def curriculum_row(root: Path, precompile: bool, total_s: float) -> dict:
    """The row of the curriculum whose stages are ``root``/a and ``root``/b."""
    a, b = stage_row(root / "a"), stage_row(root / "b")
    return {"precompile": precompile, "stage_a": a, "stage_b": b, "total_s": total_s,
            "env_steps": a["env_steps"] + b["env_steps"]}


def run_curriculum(root: Path, precompile: bool, ta: float, tb: float, train_options: list[str]) -> float:
    """Runs the curriculum into ``root``/a and ``root``/b with an empty cache ``root``/cache,
    its output in ``root``/log; returns its seconds from start to end."""
    root.mkdir(parents=True)
    env = fresh_env(MJX_HARVEST_CACHE=str(root / "cache"), PRECOMPILE=str(precompile).lower(), TA=f"{ta:g}",
                    TB=f"{tb:g}", SIGHT="true")
    start = time.perf_counter()
    with open(root / "log", "w") as log:
        done = subprocess.run(["bash", str(CURRICULUM), str(root / "a"), str(root / "b"), *train_options],
                              stdout=log, stderr=subprocess.STDOUT, env=env)
    if done.returncode != 0:
        raise SystemExit(f"the curriculum with precompile={precompile} failed: see {root / 'log'}")
    return time.perf_counter() - start


def stage_cells(stage: dict) -> list[str]:
    """A stage's seconds to compiled, env steps and wall clock (s) as table cells."""
    return [f"{stage['compile_s']:.0f}", f"{stage['env_steps']:,}", f"{stage['wall_clock_s']:.0f}"]


def print_table(console: Console, rows: list[dict], title: str) -> None:
    """One row per curriculum (``ahead``: stage B compiled beside stage A): per stage seconds
    to compiled, env steps and wall clock, then the whole's seconds and env steps."""
    table = Table(title=title)
    for col in ("ahead", "A comp s", "A steps", "A s", "B comp s", "B steps", "B s", "total s", "steps"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row("yes" if r["precompile"] else "no", *stage_cells(r["stage_a"]), *stage_cells(r["stage_b"]),
                      f"{r['total_s']:.0f}", f"{r['env_steps']:,}")
    console.print(table)


def main(ta: float = 250.0, tb: float = 230.0, train_options: str = "", precompile: tuple[bool, ...] = (False, True),
         runs: Path | None = None, out: Path = Path("benchmarks/results/curriculum_compile_ahead.json")) -> None:
    """Runs the curriculum once per ``precompile`` value and writes ``out``.

    Args:
      ta: stage A's wall-clock budget (s, compilation included).
      tb: stage B's.
      train_options: train options for both stages, as one string joined by "=" (it begins with "--"):
        --train-options="--preset cpu --num-envs 4".
      precompile: the curricula to run: with stage B compiled beside stage A (true), without (false).
      runs: where the run directories go, one folder per curriculum (default: a temporary one,
        removed at the end); it must not exist yet.
      out: the results JSON.
    """
    if runs is not None and runs.exists():
        raise SystemExit(f"{runs} exists: the curriculum would skip a stage A it finds trained; name a new folder")
    console = Console()
    with tempfile.TemporaryDirectory() as scratch:
        root = runs or Path(scratch)
        rows = []
        for ahead in precompile:
            console.print(f"the curriculum with stage B compiled {'beside stage A' if ahead else 'by itself'}...")
            folder = root / f"precompile_{str(ahead).lower()}"
            rows.append(curriculum_row(folder, ahead, run_curriculum(folder, ahead, ta, tb, shlex.split(train_options))))
    import mjx_harvest  # noqa: F401  (after the runs: jax in this process takes no GPU memory from them)
    from mjx_harvest.provenance import provenance, write_json

    result = {**provenance(), "task": "harvest", "ta_s": ta, "tb_s": tb, "train_options": train_options,
              "cpu_count": os.cpu_count(), "rows": rows}
    write_json(out, result)
    print_table(console, rows, f"the soft curriculum, stage B with sight, TA={ta:g} s TB={tb:g} s ({result['device']})")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    tyro.cli(main)
