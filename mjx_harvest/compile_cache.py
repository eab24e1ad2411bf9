"""JAX's persistent compilation cache, so a second run skips XLA compilation."""

import os
from pathlib import Path

import jax

DEFAULT_CACHE_DIR = Path(os.environ.get("MJX_HARVEST_CACHE", Path.home() / ".cache" / "mjx_harvest" / "xla"))


# Programs that compile in less than this many seconds are not cached (they cost more to
# read back than to compile again); a test that counts cache hits sets it to 0.
MIN_COMPILE_TIME_S = 1.0


def enable_compile_cache(cache_dir: Path = DEFAULT_CACHE_DIR) -> None:
    """Caches under ``cache_dir`` every compiled program that took at least
    ``MIN_COMPILE_TIME_S`` to compile."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache_dir))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_TIME_S)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
