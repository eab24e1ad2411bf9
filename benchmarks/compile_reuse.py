"""What a second training run that changes only a traced task parameter reuses of the first's compilation.

A task's traced parameters (harvest's reward weights such as ``r_c``, its OSC gains) are
arguments of every program a run compiles (``mjx_harvest.trainer.trace_run``), so a run
that changes only them lowers to the same StableHLO as the first, and JAX's persistent
compilation cache hands it the first run's executables. This script runs both in fresh
Python processes sharing one empty cache folder: the first run as configured, the second
with ``--override`` on top. Per run it reports ``trace_s``, ``lower_s`` and ``compile_s``
(compiled side by side, as ``mjx-harvest train`` does) and a hash of each program's
StableHLO; ``same_programs`` says which programs the two runs share, ``compile_speedup``
is the first run's ``compile_s`` over the second's. Prints a table and writes
``benchmarks/results/compile_reuse.json``.

    python benchmarks/compile_reuse.py --task harvest --algo ppo --preset cpu --override r_c=20
"""

import hashlib
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Literal

import tyro
from rich.console import Console
from rich.table import Table

from fresh_process import row_from


def measure_here(task: str, algo: str, preset: str, config: tuple[str, ...], override: tuple[str, ...],
                 cache_dir: Path) -> dict:
    """One run's timings and program hashes in this process, the cache in ``cache_dir``."""
    import mjx_harvest  # noqa: F401  (sets the XLA flags before jax starts)

    from mjx_harvest import train_presets
    from mjx_harvest.compile_cache import enable_compile_cache
    from mjx_harvest.overrides import parse_overrides
    from mjx_harvest.run_dir import RunSpec
    from mjx_harvest.trainer import compile_programs, trace_run

    enable_compile_cache(cache_dir)
    fields = {**train_presets.preset(task, algo, preset), **parse_overrides(config)}
    spec = RunSpec.new(task, algo, fields, parse_overrides(override))
    start = time.perf_counter()
    _, _, _, traced = trace_run(spec)
    traced_at = time.perf_counter()
    lowered = {name: program.lower() for name, program in traced.items()}
    lowered_at = time.perf_counter()
    compile_programs(lowered)
    return {"override": list(override), "trace_s": traced_at - start, "lower_s": lowered_at - traced_at,
            "compile_s": time.perf_counter() - lowered_at,
            "program_sha1": {name: hashlib.sha1(program.as_text().encode()).hexdigest()
                             for name, program in lowered.items()}}


def measure_in_subprocess(task: str, algo: str, preset: str, config: tuple[str, ...], override: tuple[str, ...],
                          cache_dir: Path) -> dict:
    """``measure_here`` in a fresh interpreter; its row is the last line it prints."""
    command = [str(Path(__file__).resolve()), "--task", task, "--algo", algo, "--preset", preset,
               "--cache-dir", str(cache_dir), *(("--config", *config) if config else ()),
               *(("--override", *override) if override else ())]
    return row_from(command, f"the run with override {list(override)}")


def print_table(console: Console, rows: list[dict], title: str) -> None:
    """One row per run, times in seconds."""
    table = Table(title=title)
    for col in ("run", "override", "trace s", "lower s", "compile s"):
        table.add_column(col, justify="right")
    for name, r in zip(("first (empty cache)", "second"), rows):
        table.add_row(name, " ".join(r["override"]) or "-", f"{r['trace_s']:.1f}", f"{r['lower_s']:.1f}",
                      f"{r['compile_s']:.1f}")
    console.print(table)


def main(task: str = "harvest", algo: Literal["sac", "ppo"] = "ppo", preset: Literal["cpu", "gpu"] = "cpu",
         config: tuple[str, ...] = (), override: tuple[str, ...] = (), cache_dir: Path | None = None,
         out: Path = Path("benchmarks/results/compile_reuse.json")) -> None:
    """Measures the two runs, each in its own process, and writes ``out``.

    Args:
      task: registered task name.
      algo: the learner.
      preset: the learner preset whose programs are compiled (``gpu``: the real run's sizes).
      config: learner config fields on top of the preset, as key=value.
      override: task config fields that the second run changes, as key=value (traced ones,
        e.g. harvest's r_c=20, for a reuse); required.
      cache_dir: measure one run in this process with this cache folder and print its row
        as JSON (what each subprocess runs), with ``override`` as that run's own.
      out: the results JSON.
    """
    if cache_dir is not None:
        print(json.dumps(measure_here(task, algo, preset, config, override, cache_dir)))
        return
    if not override:
        raise SystemExit("give the task config fields the second run changes, e.g. --override r_c=20")
    import mjx_harvest  # noqa: F401  (sets the XLA flags)
    from mjx_harvest.provenance import provenance, write_json

    console = Console()
    with tempfile.TemporaryDirectory() as cache:
        rows = []
        for changed in ((), override):
            console.print(f"compiling {task} {algo} ({preset} preset), override {list(changed)}...")
            rows.append(measure_in_subprocess(task, algo, preset, config, changed, Path(cache)))
    first, second = rows
    same = {name: first["program_sha1"][name] == second["program_sha1"].get(name) for name in first["program_sha1"]}
    result = {**provenance(), "task": task, "algo": algo, "preset": preset, "config": list(config),
              "cpu_count": os.cpu_count(), "rows": rows, "same_programs": same,
              "compile_speedup": first["compile_s"] / second["compile_s"]}
    write_json(out, result)
    print_table(console, rows, f"{task} {algo} compilation, then again with {' '.join(override)} ({result['device']})")
    console.print(f"programs the second run shares: {', '.join(n for n, s in same.items() if s) or 'none'}; "
                  f"its compilation {result['compile_speedup']:.1f}x faster")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    tyro.cli(main)
