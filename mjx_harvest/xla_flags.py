"""XLA flags that the package sets before jax starts its backends (DESIGN.md §5).

On the CPU, XLA's fusion emitters make MJX's forward kinematics cost grow about tenfold with
every level of the kinematic tree (about 90x slower steps for the FR3 on 2 cores, jax 0.7 to
0.10); turning them off changes no result. On the GPU, letting Triton take every GEMM gives
about 30% on MJX. A flag that the user already set in ``XLA_FLAGS`` is left as it is, so
``XLA_FLAGS=--xla_cpu_use_fusion_emitters=true`` overrides the package's choice.
"""

import os

DEFAULT_FLAGS = {
    "--xla_cpu_use_fusion_emitters": "false",
    "--xla_gpu_triton_gemm_any": "true",
}


def with_default_flags(xla_flags: str) -> str:
    """Returns ``xla_flags`` with every default flag appended that it does not name yet."""
    named = {flag.split("=")[0] for flag in xla_flags.split()}
    extra = [f"{name}={value}" for name, value in DEFAULT_FLAGS.items() if name not in named]
    return " ".join([xla_flags.strip(), *extra]).strip()


def set_default_flags() -> None:
    """Adds the default flags to the environment's ``XLA_FLAGS`` (call before jax computes)."""
    os.environ["XLA_FLAGS"] = with_default_flags(os.environ.get("XLA_FLAGS", ""))
