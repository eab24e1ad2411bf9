"""benchmarks/harvest_failures.py: per-episode outcomes of a trace and the failures' and stem
touches' counts, on hand-made traces; the stem geometry it records, against the stem body's
own frame."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from harvest_failures import (  # noqa: E402
    KINDS, episode_totals, failure_record, layout_outcomes, summarise_failures, summarise_stem_touches)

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


def test_failure_record_reads_the_stem_from_the_stem_bodys_axis(harvest_env, harvest_fns):
    """Two reset layouts: the stem body's z axis (the capsule's axis, as MuJoCo's forward
    kinematics places it) gives the tilt from the vertical and the cosine to the tool
    point's offset from the fruit."""
    reset, _ = harvest_fns
    states = [reset(jax.random.PRNGKey(k)) for k in (4, 5)]
    batch = jax.tree.map(lambda *x: jnp.stack(x), *states)
    got = jax.device_get(failure_record(harvest_env)(batch))
    stem_body = mujoco.mj_name2id(harvest_env.mj_model, mujoco.mjtObj.mjOBJ_BODY, "branch0")
    for i, state in enumerate(states):
        axis = np.asarray(state.data.xmat[stem_body]).reshape(3, 3)[:, 2]
        offset = np.asarray(state.data.site_xpos[harvest_env.tcp_site]) - np.asarray(state.info["fruit_pos"])
        np.testing.assert_allclose(got["stem_tilt_rad"][i], np.arccos(axis[2]), atol=1e-4)
        np.testing.assert_allclose(got["stem_cos"][i], offset @ axis / np.linalg.norm(offset), atol=1e-4)
        np.testing.assert_allclose(got["distance_m"][i], np.linalg.norm(offset), rtol=1e-5)
    assert got["stem_tilt_rad"][0] != got["stem_tilt_rad"][1]


def _stem_trace() -> dict[str, np.ndarray]:
    """Three episodes of up to 3 agent steps, [steps, episodes]: 0 touches the stem at step
    1 and harvests at step 2 (touching it again); 1 never touches it and harvests at step 0;
    2 touches it at step 0 only and runs out the 3 steps."""
    return {
        "reward": np.array([[0.0, 2.0, -5.0], [-5.0, NAN, -1.0], [-3.0, NAN, -1.0]]),
        "success": np.array([[0.0, 1.0, 0.0], [0.0, NAN, 0.0], [1.0, NAN, 0.0]]),
        "collision_stem": np.array([[0.0, 0.0, 1.0], [1.0, NAN, 0.0], [1.0, NAN, 0.0]]),
        "distance_m": np.array([[0.2, 0.01, 0.1], [0.05, NAN, 0.12], [0.02, NAN, 0.15]]),
        "stem_cos": np.array([[0.1, -0.5, 0.9], [0.7, NAN, 0.2], [0.8, NAN, 0.1]]),
        "stem_tilt_rad": np.array([[0.6, 0.1, 0.3], [0.6, NAN, 0.3], [0.6, NAN, 0.3]]),
    }


def test_summarise_stem_touches_reads_each_first_touch():
    summary = summarise_stem_touches(_stem_trace(), control_dt_s=0.5)
    assert summary["episodes"] == 3 and summary["touched"] == 2 and summary["touched_harvested"] == 1
    first, second = summary["layouts"]
    assert first == {"layout": 0, "harvested": True, "first_touch_s": 1.0, "steps_before_end": 1,
                     "distance_m": 0.05, "stem_cos": 0.7, "stem_tilt_rad": 0.6}
    assert second == {"layout": 2, "harvested": False, "first_touch_s": 0.5, "steps_before_end": 2,
                      "distance_m": 0.1, "stem_cos": 0.9, "stem_tilt_rad": 0.3}
    assert summary["touched_in_last_step"] == 0
    np.testing.assert_allclose(summary["first_touch_s_median"], 0.75)
    assert [band["layouts"] for band in summary["by_tilt"]] == [1, 1, 1]
    assert [band["touch_rate"] for band in summary["by_tilt"]] == [0.0, 1.0, 1.0]
