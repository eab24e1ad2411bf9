"""Base of the tasks that step one MuJoCo model with MJX at a fixed agent period."""

import functools
from typing import Any

import jax
import mujoco
from mujoco import mjx

from mjx_harvest.env import Env


class MjxEnv(Env):
    """An ``Env`` on ``mj_model``: the MJX model, the physics step ``physics_dt_s`` [s],
    ``substeps`` physics steps per agent step (``config.control_dt_s``) and
    ``episode_length`` agent steps per episode (``config.episode_s``).

    ``mjx_step(data)`` and ``mjx_forward(data)`` are ``mjx.step`` and ``mjx.forward`` on the
    model under ``jax.jit``, made once per env. They stay pure functions that ``vmap``,
    ``scan`` and ``jit`` pass through, and XLA inlines them (no call is left in a compiled
    program, though its optimised HLO is not identical). What the ``jit`` buys is JAX's
    trace cache: every program built on this env (a reset, a batched step, a training
    chunk, an evaluation) reuses one trace of MJX's physics, and of its ``vmap``, instead
    of tracing it again (about 10 s per harvest program on two CPU cores, most of a test's
    time when compiled programs come from the persistent cache).
    """

    def __init__(self, config: Any, mj_model: mujoco.MjModel):
        super().__init__(config)
        self.mj_model = mj_model
        self.model = mjx.put_model(mj_model)
        self.physics_dt_s = float(mj_model.opt.timestep)
        self.substeps = int(round(config.control_dt_s / self.physics_dt_s))
        self._episode_steps = int(round(config.episode_s / config.control_dt_s))
        self.mjx_step = jax.jit(functools.partial(mjx.step, self.model))
        self.mjx_forward = jax.jit(functools.partial(mjx.forward, self.model))

    @property
    def episode_length(self) -> int:
        return self._episode_steps
