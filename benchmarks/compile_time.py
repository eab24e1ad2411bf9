"""How long a training run takes to compile: its programs one after another against side by side.

``mjx-harvest train`` traces a run's programs (init, chunk, evaluate and a shorter last
chunk where there is one) one after the other, then compiles them in threads
(``mjx_harvest.trainer.compile_programs``). This script measures both halves for one run:
each mode runs in a fresh Python process without the persistent compilation cache, so
neither finds a program already compiled. Per mode it reports ``trace_s`` (building the
run and tracing its programs to jaxprs), ``lower_s`` (lowering them to StableHLO, also per
program), both serial in either mode, and ``compile_s`` (XLA compilation), in serial mode
also per program; ``speedup`` is serial over parallel ``compile_s``. Prints a table and
writes ``benchmarks/results/compile_time.json``.

    python benchmarks/compile_time.py --task harvest --algo ppo --preset gpu
"""

import json
import os
import time
from pathlib import Path
from typing import Literal

import tyro
from rich.console import Console
from rich.table import Table

from fresh_process import row_from

Mode = Literal["serial", "parallel"]


def measure_here(task: str, algo: str, preset: str, config: tuple[str, ...], mode: Mode) -> dict:
    """One mode's timings in this process (which must not have compiled these programs)."""
    import mjx_harvest  # noqa: F401  (sets the XLA flags before jax starts)
    import jax

    from mjx_harvest import train_presets
    from mjx_harvest.overrides import parse_overrides
    from mjx_harvest.run_dir import RunSpec
    from mjx_harvest.trainer import compile_programs, trace_run

    if jax.config.jax_compilation_cache_dir:
        raise SystemExit("the persistent compilation cache is on (JAX_COMPILATION_CACHE_DIR): it would hide compilation")
    spec = RunSpec.new(task, algo, {**train_presets.preset(task, algo, preset), **parse_overrides(config)}, {})
    start = time.perf_counter()
    _, _, _, traced = trace_run(spec)
    row = {"mode": mode, "programs": list(traced), "trace_s": time.perf_counter() - start, "per_program_lower_s": {}}
    lowered = {}
    for name, program in traced.items():
        start = time.perf_counter()
        lowered[name] = program.lower()
        row["per_program_lower_s"][name] = time.perf_counter() - start
    row["lower_s"] = sum(row["per_program_lower_s"].values())
    if mode == "serial":
        row["per_program_compile_s"] = {}
        for name, program in lowered.items():
            start = time.perf_counter()
            compile_programs({name: program}, workers=1)
            row["per_program_compile_s"][name] = time.perf_counter() - start
        row["compile_s"] = sum(row["per_program_compile_s"].values())
    else:
        start = time.perf_counter()
        compile_programs(lowered)
        row["compile_s"] = time.perf_counter() - start
    row["num_envs"] = spec.algo_config.num_envs
    return row


def measure_in_subprocess(task: str, algo: str, preset: str, config: tuple[str, ...], mode: Mode) -> dict:
    """``measure_here`` in a fresh interpreter; its row is the last line it prints."""
    command = [str(Path(__file__).resolve()), "--task", task, "--algo", algo, "--preset", preset,
               "--only", mode, *(("--config", *config) if config else ())]
    return row_from(command, f"the {mode} measurement")  # the persistent cache off


def print_table(console: Console, rows: list[dict], title: str) -> None:
    """One row per mode, times in seconds."""
    table = Table(title=title)
    for col in ("mode", "trace s", "lower s", "compile s", "compile s per program"):
        table.add_column(col, justify="right")
    for r in rows:
        compiled = ", ".join(f"{k} {v:.1f}" for k, v in r.get("per_program_compile_s", {}).items()) or "-"
        table.add_row(r["mode"], f"{r['trace_s']:.1f}", f"{r['lower_s']:.1f}", f"{r['compile_s']:.1f}", compiled)
    console.print(table)


def main(task: str = "harvest", algo: Literal["sac", "ppo"] = "ppo", preset: Literal["cpu", "gpu"] = "cpu",
         config: tuple[str, ...] = (), modes: tuple[Mode, ...] = ("serial", "parallel"),
         only: Mode | None = None, out: Path = Path("benchmarks/results/compile_time.json")) -> None:
    """Measures each mode in its own process and writes ``out``.

    Args:
      task: registered task name.
      algo: the learner.
      preset: the learner preset whose programs are compiled (``gpu``: the real run's sizes).
      config: learner config fields on top of the preset, as key=value.
      modes: the modes to measure, in this order.
      only: measure this one mode in this process and print its row as JSON (what each
        subprocess runs).
      out: the results JSON.
    """
    if only is not None:
        print(json.dumps(measure_here(task, algo, preset, config, only)))
        return
    import mjx_harvest  # noqa: F401  (sets the XLA flags)
    from mjx_harvest.provenance import provenance, write_json

    console = Console()
    rows = []
    for mode in modes:
        console.print(f"measuring {mode} compilation of {task} {algo} ({preset} preset)...")
        rows.append(measure_in_subprocess(task, algo, preset, config, mode))
    by_mode = {r["mode"]: r for r in rows}
    speedup = (by_mode["serial"]["compile_s"] / by_mode["parallel"]["compile_s"]
               if {"serial", "parallel"} <= set(by_mode) else None)
    result = {**provenance(), "task": task, "algo": algo, "preset": preset, "config": list(config),
              "cpu_count": os.cpu_count(), "rows": rows, "speedup": speedup}
    write_json(out, result)
    print_table(console, rows, f"{task} {algo} compilation ({result['device']}, {os.cpu_count()} CPUs)")
    if speedup is not None:
        console.print(f"parallel compilation {speedup:.2f}x faster than serial")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    tyro.cli(main)
