"""Shared fixtures: one env and one set of compiled functions per test session.

``mjx_harvest`` is imported first so that its XLA flags are set before jax starts, and the
persistent compilation cache is on, so repeated runs skip most of XLA's compile time.
"""

import jax
import pytest

import mjx_harvest
from mjx_harvest.compile_cache import enable_compile_cache
from mjx_harvest.wrappers import Batched

enable_compile_cache()

# A short agent period keeps CPU tests fast: 20 physics steps per agent step, 10 steps.
FAST_HARVEST = dict(control_dt_s=0.02, episode_s=0.2)


@pytest.fixture(scope="session")
def harvest_env():
    """The harvest task with a 20 ms agent period (same physics and control law)."""
    return mjx_harvest.make("harvest", **FAST_HARVEST)


@pytest.fixture(scope="session")
def harvest_fns(harvest_env):
    """Jitted ``reset`` and ``step`` of ``harvest_env``, compiled once per session."""
    return jax.jit(harvest_env.reset), jax.jit(harvest_env.step)


@pytest.fixture(scope="session")
def ball_balance_env():
    """The ball_balance task with its defaults (10 ms agent period, 10 s episodes)."""
    return mjx_harvest.make("ball_balance")


@pytest.fixture(scope="session")
def ball_balance_fns(ball_balance_env):
    """Jitted ``reset(key, params)`` and ``step`` of ``ball_balance_env`` batched over two
    episodes, compiled once per session (always pass params, so that one trace serves)."""
    batched = Batched(ball_balance_env, 2)
    return jax.jit(batched.reset), jax.jit(batched.step)
