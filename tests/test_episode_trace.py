"""Episode traces: per-step values against a plain loop over env.step, their NaN tails, the
plot, and ``mjx-harvest trace``."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_harvest import cli
from mjx_harvest.episode_trace import episode_ends, make_trace, plot_trace
from mjx_harvest.wrappers import Batched
from trigger_env import TriggerConfig, TriggerEnv

TRIGGER_AT = jnp.array([1.0, 2.0, 3.0, 99.0])  # the step at which each of 4 episodes fires; the last never


def fire_on_schedule(state):
    """[4, 1]: 1 in the step numbered TRIGGER_AT of each row (the obs counts steps taken)."""
    return (state.obs[:, :1] + 1.0 == TRIGGER_AT[:, None]).astype(jnp.float32)


def test_trace_matches_a_loop_over_step_and_is_nan_after_each_episode():
    """Episodes fire at steps 1, 2, 3 (reward 1, ``hit`` 1) or run out at 6: the trace of 8
    steps equals a Python loop over the batched step up to each episode's last step."""
    env = TriggerEnv(TriggerConfig(episode_steps=6))
    trace = jax.jit(make_trace(env, fire_on_schedule, 4, 8))(jax.random.PRNGKey(0))
    batched = Batched(env, 4)
    state, live = batched.reset(jax.random.PRNGKey(0)), np.ones(4, bool)
    for t in range(8):
        state = batched.step(state, fire_on_schedule(state))
        for name, value in (("reward", state.reward), ("hit", state.metrics["hit"])):
            got = np.asarray(trace[name][t])
            np.testing.assert_array_equal(got[live], np.asarray(value)[live])
            assert np.isnan(got[~live]).all()
        live &= np.asarray(state.done) == 0
    np.testing.assert_array_equal(np.nansum(trace["hit"], axis=0), [1, 1, 1, 0])
    np.testing.assert_array_equal(episode_ends(trace), [1, 2, 3, 6])


def test_trace_records_what_record_reads_from_each_steps_state():
    """``record`` reads the obs's step count after each step: 1, 2, ... up to each
    episode's last step (1, 2, 3 and 6), NaN after."""
    env = TriggerEnv(TriggerConfig(episode_steps=6))
    trace = jax.jit(make_trace(env, fire_on_schedule, 4, 8, record=lambda s: {"count": s.obs[:, 0]}))(
        jax.random.PRNGKey(0))
    count = np.asarray(trace["count"])
    for episode, last in enumerate([1, 2, 3, 6]):
        np.testing.assert_array_equal(count[:last, episode], np.arange(1, last + 1))
        assert np.isnan(count[last:, episode]).all()


def test_plot_writes_a_png_and_names_the_quantities_on_a_bad_one(tmp_path):
    env = TriggerEnv(TriggerConfig(episode_steps=6))
    trace = jax.device_get(jax.jit(make_trace(env, fire_on_schedule, 4, 8))(jax.random.PRNGKey(0)))
    out = plot_trace({"a": trace, "b": trace}, {"a": 0.01, "b": 0.02}, tmp_path / "trace.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="choose from reward, hit"):
        plot_trace({"a": trace}, {"a": 0.01}, tmp_path / "bad.png", ("tilt",))


def test_trace_command_plots_a_baseline(tmp_path, capsys):
    """tau = g(q) holds the arm: both episodes run the 0.1 s traced (5 steps of 0.02 s)."""
    out = tmp_path / "harvest_trace.png"
    cli.trace("harvest", policy=("hold=gravity",), episodes=2, seconds=0.1,
              override=("control_dt_s=0.02", "episode_s=0.2"), out=out)
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert "hold: episodes ran 0.10, 0.10 s (of 0.10 s traced)" in capsys.readouterr().out


@pytest.mark.parametrize("kwargs, message", [
    (dict(task="harvest", episodes=0), "--episodes must be >= 1"),
    (dict(task="harvest", seconds=0.0), "--seconds > 0"),
    (dict(task="point_reach"), "tasks with them: harvest, ball_balance"),
])
def test_trace_command_rejects_bad_input(kwargs, message):
    with pytest.raises(SystemExit, match=message):
        cli.trace(**kwargs)
