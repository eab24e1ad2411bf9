"""What a nudged ``eval`` of a policy, run after its ``eval`` alone, reuses of the first's
compilation, for versions of the code side by side (e.g. before and after a change).

For each version (``--code LABEL=DIR``: a folder in which ``import mjx_harvest`` finds that
version, an installed layout such as ``benchmarks/gpu_env.sh`` makes; ``LABEL=.`` for the
package as installed here), two fresh processes share one empty compilation cache:
``mjx-harvest eval harvest --policy RUN`` alone, then the same with the late posture nudge.
Per process it reports the process's wall clock, the row's ``wall_clock_s`` (reset,
compilation or cache load, the episodes), the success rate and the cache's entries after it.
Prints a table and writes ``benchmarks/results/eval_reuse.json``.

    python benchmarks/eval_reuse.py --run runs/harvest_ppo --code after=. --episodes 16
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import tyro
from rich.console import Console
from rich.table import Table

from fresh_process import fresh_env

SOFT = ("end_on_collision=false", "leaves_collide=false")
LATE_NUDGE = ("--nudge-std", "0.15", "--nudge-after-s", "3", "--nudge-dims", "null")


def eval_command(run: Path, episodes: int, seed: int, overrides: tuple[str, ...], out: Path,
                 nudge: tuple[str, ...]) -> list[str]:
    """The ``eval`` of ``run`` over ``episodes`` layouts of ``seed`` into ``out``, nudged by
    the ``eval`` options ``nudge`` (none: alone)."""
    return ["-m", "mjx_harvest", "eval", "harvest", "--episodes", str(episodes), "--seed", str(seed),
            *(("--override", *overrides) if overrides else ()), "--out", str(out), "--policy", f"row={run}", *nudge]


def timed_process(command: list[str], code_dir: str, cache: Path) -> float:
    """Seconds ``python command`` took with ``code_dir`` first on its path ('.': as installed)
    and its compilation cache in ``cache``; SystemExit with the end of its output if it fails."""
    env = fresh_env(MJX_HARVEST_CACHE=str(cache))
    if code_dir != ".":
        env["PYTHONPATH"] = os.pathsep.join([str(Path(code_dir).resolve()), env.get("PYTHONPATH", "")])
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *command], capture_output=True, text=True, env=env, cwd=tempfile.gettempdir())
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{(done.stdout + done.stderr)[-3000:]}")
    return time.perf_counter() - start


def measure_version(label: str, code_dir: str, run: Path, episodes: int, seed: int,
                    overrides: tuple[str, ...]) -> list[dict]:
    """The eval alone, then nudged, of version ``label`` on one empty cache: a row each."""
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        cache, out = Path(scratch) / "xla", Path(scratch) / "table.json"
        for play, nudge in (("alone", ()), ("nudged", LATE_NUDGE)):
            process_s = timed_process(eval_command(run.resolve(), episodes, seed, overrides, out, nudge), code_dir, cache)
            row = json.loads(out.read_text())["rows"]["row"]
            rows.append({"code": label, "play": play, "process_s": process_s, "row_wall_clock_s": row["wall_clock_s"],
                         "success_rate": row["success_rate"], "cache_entries": len(list(cache.iterdir()))})
    return rows


def print_table(console: Console, rows: list[dict], title: str) -> None:
    """One row per process, times in seconds."""
    table = Table(title=title)
    for col in ("code", "play", "process s", "row s", "success", "cache entries"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(r["code"], r["play"], f"{r['process_s']:.1f}", f"{r['row_wall_clock_s']:.1f}",
                      f"{r['success_rate']:.3f}", str(r["cache_entries"]))
    console.print(table)


def nudged_over_alone(rows: list[dict]) -> dict[str, float]:
    """Per version, the nudged process's seconds over the lone one's."""
    seconds = {(r["code"], r["play"]): r["process_s"] for r in rows}
    return {r["code"]: seconds[r["code"], "nudged"] / seconds[r["code"], "alone"] for r in rows}


def main(run: Path, code: tuple[str, ...] = ("after=.",), episodes: int = 256, seed: int = 1,
         override: tuple[str, ...] = SOFT, out: Path = Path("benchmarks/results/eval_reuse.json")) -> None:
    """Measures every version in turn and writes ``out``.

    Args:
      run: the harvest run directory whose policy is played.
      code: the versions, as LABEL=DIR (DIR first on the path; '.': the package as installed).
      episodes: layouts per eval.
      seed: the layouts' seed.
      override: task config fields of both evals (default: the soft reading).
      out: the results JSON.
    """
    if not (run / "config.json").exists():
        raise SystemExit(f"{run} is not a run directory: it has no config.json")
    versions = [spec.split("=", 1) for spec in code]
    if any(len(v) != 2 or not v[0] for v in versions):
        raise SystemExit(f"--code takes LABEL=DIR, got {list(code)}")
    import mjx_harvest  # noqa: F401  (sets the XLA flags)
    from mjx_harvest.provenance import provenance, write_json

    console = Console()
    rows = []
    for label, code_dir in versions:
        console.print(f"{label} ({code_dir}): eval alone, then nudged, on one empty cache...")
        rows.extend(measure_version(label, code_dir, run, episodes, seed, override))
    result = {**provenance(), "run": str(run), "episodes": episodes, "seed": seed, "override": list(override),
              "nudge": list(LATE_NUDGE), "code": dict(versions), "rows": rows,
              "nudged_over_alone": nudged_over_alone(rows)}
    write_json(out, result)
    print_table(console, rows, f"eval alone, then nudged, {episodes} episodes ({result['device']})")
    console.print(f"nudged process over the lone one: {result['nudged_over_alone']}")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    tyro.cli(main)
