"""benchmarks/harvest_failures.py: per-episode outcomes of a trace and the failures' counts,
on hand-made traces."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from harvest_failures import KINDS, episode_totals, layout_outcomes, summarise_failures  # noqa: E402

NAN = np.nan


def _trace() -> dict[str, np.ndarray]:
    """Three episodes of up to 3 agent steps, [steps, episodes]: 0 harvests at step 2; 1
    hits the stem at step 1 and ends there; 2 runs out the 3 steps pressed into a leaf from
    step 2 on, its collision at step 1 (a leaf) not ending it."""
    trace = {
        "reward": np.array([[-1.0, -5.0, -5.0], [2.0, NAN, -1.0], [NAN, NAN, -1.0]]),
        "success": np.array([[0.0, 0.0, 0.0], [1.0, NAN, 0.0], [NAN, NAN, 0.0]]),
        "collision": np.array([[0.0, 1.0, 1.0], [0.0, NAN, 0.0], [NAN, NAN, 0.0]]),
        "distance_m": np.array([[0.2, 0.3, 0.25], [0.01, NAN, 0.12], [NAN, NAN, 0.15]]),
    }
    for kind in KINDS:
        trace[f"collision_{kind}"] = np.zeros((3, 3))
        trace[f"touching_{kind}"] = np.zeros((3, 3))
    trace["collision_stem"][0, 1] = trace["collision_leaf"][0, 2] = 1.0
    trace["touching_leaf"][1:, 2] = 1.0
    for name in trace:  # NaN after each episode's last step, as make_trace writes
        trace[name][1:, 1] = NAN
        trace[name][2, 0] = NAN
    return trace


def test_layout_outcomes_reads_each_episodes_end():
    outcome = layout_outcomes(_trace())
    np.testing.assert_array_equal(outcome["harvested"], [True, False, False])
    np.testing.assert_array_equal(outcome["collided"], [False, True, True])
    np.testing.assert_allclose(outcome["closest_m"], [0.01, 0.3, 0.12])
    np.testing.assert_allclose(outcome["last_m"], [0.01, 0.3, 0.15])
    np.testing.assert_allclose(outcome["leaf_share"], [0.0, 0.0, 2 / 3])
    np.testing.assert_array_equal(outcome["hit_stem"], [False, True, False])
    np.testing.assert_array_equal(outcome["end_leaf"], [False, False, True])
    np.testing.assert_allclose(episode_totals(_trace())["score"], [1.0, -5.0, -7.0])


def test_failures_are_named_by_their_collision_or_what_holds_them_at_the_time_limit():
    """Ending on a collision, episode 1 is the stem's and episode 2 the collision's leaf;
    with collisions not ending episodes both run to the time limit, 1 touching nothing at
    its end and 2 a leaf. The OSC harvests episode 2's layout only."""
    outcome = layout_outcomes(_trace())
    osc = np.array([False, False, True])
    ending = summarise_failures(outcome, osc, end_on_collision=True)
    assert ending["failed"] == 2 and ending["ended_by"] == {"collision": 2, "time_limit": 0}
    assert [row["by"] for row in ending["layouts"]] == ["stem", "leaf"]
    assert ending["osc_harvests_failed"] == 1 and ending["layouts"][1]["osc_harvests"]
    going_on = summarise_failures(outcome, osc, end_on_collision=False)
    assert going_on["ended_by"] == {"collision": 0, "time_limit": 2}
    assert going_on["by"] == {"leaf": 1, "stem": 0, "branch": 0, "floor": 0, "self": 0, "nothing": 1}
    assert going_on["last_m_median"] == (0.3 + 0.15) / 2 and going_on["closest_m_median"] == (0.3 + 0.12) / 2
