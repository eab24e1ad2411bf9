"""A measurement in a fresh Python process, so that nothing it times was compiled before it."""

import json
import os
import subprocess
import sys


def fresh_env(**extra: str) -> dict[str, str]:
    """This process's environment without ``JAX_COMPILATION_CACHE_DIR`` (the measuring script
    chooses the cache, if any), ``extra`` on top."""
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    return {**env, **extra}


def row_from(command: list[str], what: str) -> dict:
    """The JSON row that ``python command`` prints as its last line, run in ``fresh_env()``;
    SystemExit naming ``what`` with the end of its stderr if it fails."""
    done = subprocess.run([sys.executable, *command], capture_output=True, text=True, env=fresh_env())
    if done.returncode != 0:
        raise SystemExit(f"{what} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])
