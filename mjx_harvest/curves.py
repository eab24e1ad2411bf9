"""Learning-curve plots (PNG) from a run's ``metrics.jsonl``."""

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import EngFormatter  # noqa: E402

from mjx_harvest.metrics_log import read_rows  # noqa: E402

_NOT_PLOTTED = {"chunk", "seed", "env_steps", "wall_clock_s"}


def curves_figure(rows: list[dict], title: str = "", metrics: tuple[str, ...] = ()) -> plt.Figure:
    """One panel per metric against env steps, one line per seed: ``metrics`` in their order,
    or every metric with ``episode_return`` first. Each point is marked, so that a metric
    logged once (an evaluation at the end) still shows, and the panels share the env-steps
    axis. Raises ValueError on a metric the rows lack."""
    logged = {k for r in rows for k in r} - _NOT_PLOTTED
    unknown = [m for m in metrics if m not in logged]
    if unknown:
        raise ValueError(f"no metric {', '.join(unknown)} in this run; choose from {', '.join(sorted(logged))}")
    names = list(metrics) or sorted(logged, key=lambda n: (n != "episode_return", n))
    cols = min(3, len(names))
    rows_n = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 3.0 * rows_n), squeeze=False, sharex="all",
                             layout="constrained")  # keeps the title clear of the top panels
    for ax, name in zip(axes.flat, names):
        for seed in sorted({r["seed"] for r in rows}):
            points = [(r["env_steps"], r[name]) for r in rows if r["seed"] == seed and r.get(name) is not None]
            if points:
                ax.plot(*zip(*points), marker="o", markersize=3, label=f"seed {seed}")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("env steps")
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))  # 100k, not 100000 (the labels overlap)
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    if axes.flat[0].lines:
        axes.flat[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def plot_curves(rows: list[dict], path: Path, title: str = "", metrics: tuple[str, ...] = ()) -> None:
    """Writes ``curves_figure(rows, title, metrics)`` to the PNG ``path``."""
    fig = curves_figure(rows, title, metrics)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_run(metrics_jsonl: Path, path: Path, title: str = "", metrics: tuple[str, ...] = ()) -> None:
    """``plot_curves`` of the rows in ``metrics_jsonl`` (nothing if it has none)."""
    rows = read_rows(metrics_jsonl)
    if rows:
        plot_curves(rows, path, title, metrics)
