"""JAX's persistent compilation cache, so a second run skips XLA compilation."""

import os
from pathlib import Path

import jax

DEFAULT_CACHE_DIR = Path(os.environ.get("MJX_HARVEST_CACHE", Path.home() / ".cache" / "mjx_harvest" / "xla"))


def enable_compile_cache(cache_dir: Path = DEFAULT_CACHE_DIR) -> None:
    """Caches every compiled program that took over a second under ``cache_dir``."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache_dir))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
