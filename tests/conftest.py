"""Shared fixtures: one env and one set of compiled functions per test session.

``mjx_harvest`` is imported first so that its XLA flags are set before jax starts, and the
persistent compilation cache is on, so repeated runs skip most of XLA's compile time.
"""

import jax
import pytest

import mjx_harvest
from mjx_harvest.compile_cache import enable_compile_cache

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
