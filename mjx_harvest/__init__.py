"""mjx_harvest: end-to-end JAX training of robot-arm RL tasks on MuJoCo MJX.

Importing the package sets the XLA flags it relies on (see ``mjx_harvest.xla_flags``) before
jax starts a backend, turns MuJoCo's OpenGL off unless ``MUJOCO_GL`` names a backend, and
imports MJX once with its notice about the absent optional Warp backend kept off stdout.
"""

import contextlib
import io
import os

from mjx_harvest.xla_flags import set_default_flags

set_default_flags()
# MuJoCo's classic renderer probes for GLFW at import by starting Python subprocesses; the
# package renders nothing, so it turns OpenGL off unless the user chose a backend.
os.environ.setdefault("MUJOCO_GL", "disable")

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401  (MJX prints a notice when Warp is not installed)

from mjx_harvest.export import load_policy  # noqa: E402
from mjx_harvest.registry import make, register, registered_names  # noqa: E402

__all__ = ["load_policy", "make", "register", "registered_names"]
