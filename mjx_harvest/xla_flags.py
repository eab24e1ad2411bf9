"""XLA flags that the package sets before jax starts its backends (DESIGN.md §5).

On the CPU, XLA's fusion emitters make MJX's forward kinematics cost grow about tenfold with
every level of the kinematic tree (about 90x slower steps for the FR3 on 2 cores, jax 0.7 to
0.10); turning them off changes no result. On the GPU, letting Triton take every GEMM gives
about 30% on MJX. A flag that the user already set in ``XLA_FLAGS`` is left as it is, so
``XLA_FLAGS=--xla_cpu_use_fusion_emitters=true`` overrides the package's choice.
"""

import os
from importlib import metadata

# flag -> (value, the jaxlib versions (major, minor) whose XLA knows it, low <= v < high).
# XLA aborts the process on a flag it does not know, so each flag is set only where it
# exists: jaxlib 0.11 dropped the CPU fusion-emitter switch.
DEFAULT_FLAGS = {
    "--xla_cpu_use_fusion_emitters": ("false", (0, 5), (0, 11)),
    "--xla_gpu_triton_gemm_any": ("true", (0, 4), (0, 11)),
}


def jaxlib_version() -> tuple[int, int]:
    """(major, minor) of the installed jaxlib, read without importing it; (0, 0) if absent."""
    try:
        major, minor = metadata.version("jaxlib").split(".")[:2]
    except metadata.PackageNotFoundError:
        return (0, 0)
    return int(major), int(minor)


def with_default_flags(xla_flags: str, version: tuple[int, int]) -> str:
    """``xla_flags`` with every default flag for jaxlib ``version`` that it does not name."""
    named = {flag.split("=")[0] for flag in xla_flags.split()}
    extra = [
        f"{name}={value}"
        for name, (value, low, high) in DEFAULT_FLAGS.items()
        if name not in named and low <= version < high
    ]
    return " ".join([xla_flags.strip(), *extra]).strip()


def set_default_flags() -> None:
    """Adds the default flags to the environment's ``XLA_FLAGS`` (call before jax computes)."""
    os.environ["XLA_FLAGS"] = with_default_flags(os.environ.get("XLA_FLAGS", ""), jaxlib_version())
