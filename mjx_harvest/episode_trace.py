"""Episode traces: what a policy's episodes do step by step, recorded and plotted.

``make_trace`` plays a few episodes side by side and keeps every agent step's reward and
env metrics (where ``make_evaluate`` keeps only their per-episode sums), ``plot_trace``
draws them against time, one panel per quantity (the reward first) and one colour per
policy, so that a person can see *when* and *how* a policy's episodes go wrong
(``mjx-harvest trace``).
"""

import itertools
from pathlib import Path
from typing import Any, Callable

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjx_harvest.env import Env, State  # noqa: E402
from mjx_harvest.wrappers import Batched  # noqa: E402

Policy = Callable[[State], jax.Array]


Record = Callable[[State], dict[str, jax.Array]]


def make_trace(env: Env, policy: Policy, num_episodes: int, steps: int, record: Record | None = None
               ) -> Callable[..., dict[str, jax.Array]]:
    """A pure ``trace(key, params=None)`` of the first ``steps`` agent steps of
    ``num_episodes`` episodes of bare ``env`` under the batched ``policy``.

    Returns per-step arrays [steps, num_episodes]: ``reward``, every metric the env reports
    and every quantity ``record`` (batched state -> {name: [num_episodes]}) reads from the
    state after the step, each at the step it was reached; NaN in the steps after an
    episode's last.
    """
    batched = Batched(env, num_episodes)

    def one_step(carry: tuple[State, jax.Array], _) -> tuple[tuple[State, jax.Array], dict[str, jax.Array]]:
        state, live = carry
        state = batched.step(state, policy(state))
        row = {"reward": state.reward, **state.metrics, **(record(state) if record else {})}
        row = {k: jnp.where(live > 0, v, jnp.nan) for k, v in row.items()}
        return (state, live * (1.0 - state.done)), row

    def trace(key: jax.Array, params: Any = None) -> dict[str, jax.Array]:
        start = batched.reset(key, params)
        return jax.lax.scan(one_step, (start, jnp.ones(num_episodes)), None, steps)[1]

    return trace


def episode_ends(trace: dict[str, np.ndarray]) -> np.ndarray:
    """[episodes] the number of agent steps each traced episode ran (the trace's length for
    one still running at its end)."""
    return np.sum(~np.isnan(np.asarray(trace["reward"])), axis=0)


def plot_trace(traces: dict[str, dict[str, np.ndarray]], dt_s: dict[str, float], path: Path,
               quantities: tuple[str, ...] = ()) -> Path:
    """Writes ``path`` (PNG): one panel per quantity (default: every one the first trace
    has), each traced episode of each policy a line against time [s] (``dt_s[policy]`` per
    agent step), one colour per policy. Raises ValueError on a quantity the traces lack."""
    recorded = sorted(next(iter(traces.values())), key=lambda name: (name != "reward", name))
    unknown = [q for q in quantities if q not in recorded]
    if unknown:
        raise ValueError(f"no quantity {', '.join(unknown)} in the trace; choose from {', '.join(recorded)}")
    names = quantities or tuple(recorded)
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.9 * len(names) + 0.6), sharex=True, squeeze=False)
    colours = itertools.cycle(plt.rcParams["axes.prop_cycle"].by_key()["color"])
    for colour, (policy, trace) in zip(colours, traces.items()):
        for ax, name in zip(axes[:, 0], names):
            values = np.asarray(trace[name])
            time_s = dt_s[policy] * np.arange(1, values.shape[0] + 1)
            lines = ax.plot(time_s, values, color=colour, linewidth=0.9, alpha=0.8)
            lines[0].set_label(policy)
            ax.set_ylabel(name, fontsize=8)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
