"""The ball_balance results table: full-episode, collision and ball-off rates, the ball's
mean distance from the plate's centre and the return, beside the paper's one number (a
best episode return of 454.7 with its own reward; ours is on another scale, README)."""

import jax
import numpy as np

from mjx_harvest.results_table import ResultsTable, standard_error

PAPER = {"sac": {"episode_return": 454.7, "collision_rate": 0.0}}
COLUMNS = (("full_episode_rate", "Full 10 s", "{:.1%}"), ("collision_rate", "Collision", "{:.1%}"),
           ("ball_off_rate", "Ball off", "{:.1%}"), ("mean_ball_dist_m", "Ball dist [m]", "{:.4f}"),
           ("episode_return", "Return", "{:.1f}"))


def summarise(totals: dict[str, jax.Array]) -> dict[str, float]:
    """A results row from per-episode totals (``make_evaluate``'s output): means over the
    episodes, the three rates each with its standard error."""
    t = {k: np.asarray(v, dtype=np.float64) for k, v in totals.items()}
    rates = {"full_episode_rate": t["full_episode"] > 0, "collision_rate": t["collision"] > 0,
             "ball_off_rate": t["ball_off"] > 0}
    return {
        "episode_return": float(t["score"].mean()),
        "episode_return_std": float(t["score"].std()),
        **{k: float(v.mean()) for k, v in rates.items()},
        **{f"{k}_se": standard_error(v) for k, v in rates.items()},
        "mean_ball_dist_m": float((t["ball_dist_m"] / t["agent_steps"]).mean()),
        "mean_episode_steps": float(t["agent_steps"].mean()),
        "nan_action_episodes": int((t["nan_action"] > 0).sum()),
        "episodes": int(t["score"].size),
    }


TABLE = ResultsTable("ball_balance: ours (the paper reports only its best return)", COLUMNS, summarise, PAPER)
