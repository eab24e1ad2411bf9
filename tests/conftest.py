"""Shared fixtures: one env and one set of compiled functions per test session.

The tests compile at LLVM optimisation level 0 (unless ``XLA_FLAGS`` names a level): on
two CPU cores that cuts the suite's time by about a fifth, most of it XLA compiling MJX
programs, while the small batches they run get slower. ``mjx_harvest`` is imported next
so that its XLA flags are set before jax starts, and the persistent compilation cache is
on, so repeated runs skip most of XLA's compile time.
"""

import os

if "--xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} --xla_backend_optimization_level=0".strip()

import jax  # noqa: E402
import pytest  # noqa: E402

import mjx_harvest  # noqa: E402
from mjx_harvest.compile_cache import enable_compile_cache  # noqa: E402
from mjx_harvest.wrappers import Batched  # noqa: E402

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
