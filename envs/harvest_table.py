"""The harvest results table: our rows beside the paper's Table I."""

import jax
import numpy as np

from mjx_harvest.envs.harvest_scene import COLLISION_KINDS
from mjx_harvest.results_table import ResultsTable, standard_error

# The paper's Table I: score, energy [J], time [s], success rate, collision rate.
PAPER_TABLE_I = {
    "osc": {"score": -2.561, "energy_j": 47.874, "time_s": 7.735, "success_rate": 0.64, "collision_rate": 0.02},
    "osc_rl": {"score": -0.517, "energy_j": 31.474, "time_s": 5.705, "success_rate": 0.98, "collision_rate": 0.0},
    "osc_rl_no_null": {"score": -1.641, "energy_j": 40.365, "time_s": 6.268, "success_rate": 0.86,
                       "collision_rate": 0.08},
    "gravity": {"score": -3.0, "energy_j": 0.0, "time_s": None, "success_rate": 0.0, "collision_rate": 0.0},
}
COLUMNS = (("score", "Score", "{:.3f}"), ("energy_j", "Energy [J]", "{:.1f}"), ("time_s", "Time [s]", "{:.2f}"),
           ("success_rate", "Success", "{:.1%}"), ("collision_rate", "Collision", "{:.1%}"))


def summarise(totals: dict[str, jax.Array]) -> dict[str, float]:
    """A table row from per-episode totals (``make_evaluate``'s output): means over the
    episodes, the energy, time, success and collision rates each with its standard error."""
    t = {k: np.asarray(v, dtype=np.float64) for k, v in totals.items()}
    per_episode = {"energy_j": t["energy_j"], "time_s": t["time_s"], "success_rate": t["success"] > 0,
                   "collision_rate": t["collision"] > 0}
    return {
        "score": float(t["score"].mean()),
        "score_std": float(t["score"].std()),
        **{k: float(v.mean()) for k, v in per_episode.items()},
        **{f"{k}_se": standard_error(v) for k, v in per_episode.items()},
        # The share of episodes whose first collision touched each kind (one contact may touch two).
        "collision_rate_by_kind": {k: float((t[f"collision_{k}"] > 0).mean()) for k in COLLISION_KINDS},
        "nan_action_episodes": int((t["nan_action"] > 0).sum()),
        "episodes": int(t["score"].size),
    }


TABLE = ResultsTable("harvest: ours vs. the paper's Table I", COLUMNS, summarise, PAPER_TABLE_I)
