"""Base of the tasks that step one MuJoCo model with MJX at a fixed agent period."""

from typing import Any

import mujoco
from mujoco import mjx

from mjx_harvest.env import Env


class MjxEnv(Env):
    """An ``Env`` on ``mj_model``: the MJX model, the physics step ``physics_dt_s`` [s],
    ``substeps`` physics steps per agent step (``config.control_dt_s``) and
    ``episode_length`` agent steps per episode (``config.episode_s``)."""

    def __init__(self, config: Any, mj_model: mujoco.MjModel):
        super().__init__(config)
        self.mj_model = mj_model
        self.model = mjx.put_model(mj_model)
        self.physics_dt_s = float(mj_model.opt.timestep)
        self.substeps = int(round(config.control_dt_s / self.physics_dt_s))
        self._episode_steps = int(round(config.episode_s / config.control_dt_s))

    @property
    def episode_length(self) -> int:
        return self._episode_steps
