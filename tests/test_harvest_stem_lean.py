"""benchmarks/harvest_stem_lean.py: the stem's lean towards the arm's start, against the stem
body's axis from MuJoCo's kinematics; the touched layouts read back from a hand-made
``stem_touches`` summary, and refused where its stems are not the reset's."""

import dataclasses
import sys
from pathlib import Path

import jax
import mujoco
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from harvest_stem_lean import LEAN_BANDS_DEG, start_stems, touched_layouts  # noqa: E402
from harvest_failures import touch_rate_by_band  # noqa: E402
from mjx_harvest.wrappers import Batched  # noqa: E402


def test_start_stems_lean_is_the_angle_from_the_stem_axis_to_the_arms_start(harvest_env):
    got = start_stems(dataclasses.asdict(harvest_env.config), seed=3, episodes=2)
    states = jax.device_get(Batched(harvest_env, 2).reset(jax.random.PRNGKey(3), harvest_env.default_params()))
    stem_body = mujoco.mj_name2id(harvest_env.mj_model, mujoco.mjtObj.mjOBJ_BODY, "branch0")
    for i in range(2):
        axis = np.asarray(states.data.xmat[i, stem_body]).reshape(3, 3)[:, 2]
        to_start = states.data.site_xpos[i, harvest_env.tcp_site] - states.info["fruit_pos"][i]
        angle = np.degrees(np.arccos(axis @ to_start / np.linalg.norm(to_start)))
        np.testing.assert_allclose(got["lean_deg"][i], angle, atol=0.01)
        np.testing.assert_allclose(got["tilt_rad"][i], np.arccos(axis[2]), atol=1e-4)
    assert 0.0 <= got["lean_deg"].min() and got["lean_deg"].max() <= 180.0


def _summary(tilts: list[float]) -> dict:
    """A ``stem_touches`` summary of 4 layouts with 1 and 3 touched, their tilts ``tilts``."""
    return {"episodes": 4, "layouts": [{"layout": 1, "stem_tilt_rad": tilts[0]}, {"layout": 3, "stem_tilt_rad": tilts[1]}]}


def test_touched_layouts_marks_the_listed_layouts_and_refuses_other_stems():
    tilt = np.array([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(touched_layouts(_summary([0.2, 0.4]), tilt, "f.json"), [False, True, False, True])
    with pytest.raises(ValueError, match="f.json: the reset layouts' stems are not the ones it recorded"):
        touched_layouts(_summary([0.2, 0.35]), tilt, "f.json")
    with pytest.raises(ValueError, match="f.json"):
        touched_layouts(_summary([0.2, 0.4]), tilt[:3], "f.json")


def test_touch_rate_by_lean_counts_each_band():
    """Leans of 10, 20, 25, 100 and 170 deg with the 20 and 170 deg layouts touched."""
    lean = np.array([10.0, 20.0, 25.0, 100.0, 170.0])
    bands = touch_rate_by_band(np.array([False, True, False, False, True]), lean, LEAN_BANDS_DEG, "lean_deg")
    assert [b["lean_deg"] for b in bands][:2] == [[0.0, 15.0], [15.0, 30.0]]
    assert [b["layouts"] for b in bands] == [1, 2, 0, 0, 0, 2]
    assert [b["touch_rate"] for b in bands] == [0.0, 0.5, None, None, None, 0.5]
