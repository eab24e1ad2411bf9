"""Learning curves of a scored curriculum, both stages end to end, against the paper's bounds.

A results JSON that ``mjx-harvest eval`` wrote for warm-started runs (e.g.
``experiments/harvest_soft_curriculum.sh`` with ``SCORE=FILE``) holds every stage of every
curriculum with its in-training evaluations (``training.ROW.stages[i].evaluations``, from
``RunDir.lineage_training``: ``env_steps``, ``success``, ``collision``, ``energy_j``). This script joins each curriculum's stages into one
curve (env steps counted from stage A's start), one line per curriculum, one panel per
measure, with the target as a dashed line (``MEASURES``: the paper's OSC + RL row, with
collisions at most 1%, the bounds the project trains for) and the scores of the
curriculum's rows over their ``episodes`` layouts (the policy alone and, where scored,
``NAME_nudged``) as marks at its last env step. Writes a PNG.

    python benchmarks/curriculum_curves.py benchmarks/results/harvest_soft_rc20_ke095_10min_gpu.json \\
      --out docs/harvest_soft_rc20_ke095_curves.png
"""

import json
from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import tyro  # noqa: E402
from matplotlib.ticker import PercentFormatter  # noqa: E402


class Measure(NamedTuple):
    """A panel: the evaluations' key, the results row's key, its title and its target."""
    evaluation: str
    row: str
    title: str
    target: float
    side: str  # "at least" or "at most"


MEASURES = (Measure("success", "success_rate", "success", 0.98, "at least"),
            Measure("collision", "collision_rate", "collisions", 0.01, "at most"),
            Measure("energy_j", "energy_j", "energy [J]", 31.5, "at most"))
NUDGED = "_nudged"


def curriculum_curve(stages: list[dict]) -> list[dict]:
    """The stages' evaluations in order, each ``env_steps`` counted from the first stage's
    start: a stage's own count plus the env steps of the stages before it."""
    curve, before = [], 0
    for stage in stages:
        curve += [{**e, "env_steps": before + e["env_steps"]} for e in stage["evaluations"]]
        before += stage["env_steps"]
    return curve


def curriculum_names(table: dict) -> list[str]:
    """The rows of ``table`` that are curricula of their own (not ``NAME_nudged``) and whose
    training lists its stages' evaluations; SystemExit naming the file's lack otherwise."""
    training = table.get("training", {})
    names = [n for n, t in training.items()
             if not n.endswith(NUDGED) and all("evaluations" in s for s in t.get("stages", [{}]))]
    if not names:
        raise SystemExit("no training row lists its stages' evaluations (training.ROW.stages[i].evaluations)")
    return names


def curriculum_figure(table: dict, title: str) -> plt.Figure:
    """One panel per measure of ``MEASURES``; see the module's docstring."""
    fig, axes = plt.subplots(1, len(MEASURES), figsize=(4.2 * len(MEASURES), 3.2), layout="constrained")
    for name in curriculum_names(table):
        curve = curriculum_curve(table["training"][name]["stages"])
        end = curve[-1]["env_steps"]
        for ax, measure in zip(axes, MEASURES):
            line, = ax.plot([e["env_steps"] for e in curve], [e[measure.evaluation] for e in curve], marker="o",
                            markersize=3, label=f"{name} (in-training evaluations)")
            for suffix, marker in (("", "s"), (NUDGED, "*")):
                row = table["rows"].get(name + suffix)
                if row is not None:
                    ax.plot(end, row[measure.row], marker=marker, markersize=9, color=line.get_color(),
                            linestyle="none", label=f"{name + suffix} ({row.get('episodes', '?')} layouts)")
    for ax, measure in zip(axes, MEASURES):
        ax.axhline(measure.target, color="black", linestyle="--", linewidth=1, label="target")
        ax.set_title(f"{measure.title}, target {measure.side} {measure.target:g}", fontsize=10)
        if measure.row.endswith("_rate"):
            ax.yaxis.set_major_formatter(PercentFormatter(1.0))
        ax.set_xlabel("env steps from stage A's start")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    fig.suptitle(title)
    return fig


def main(results: tyro.conf.Positional[Path], out: Path, title: str = "") -> None:
    """Writes the curves of the curricula in ``results`` (a results JSON) to the PNG ``out``."""
    if not results.is_file():
        raise SystemExit(f"no results file {results}: pass a JSON of benchmarks/results/")
    fig = curriculum_figure(json.loads(results.read_text()), title or results.name)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")


if __name__ == "__main__":
    tyro.cli(main)
