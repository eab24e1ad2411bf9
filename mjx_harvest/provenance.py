"""Where a result came from: device, date, commit and command, for every results JSON."""

import datetime
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import jax


def device_name() -> str:
    """The first jax device's kind, e.g. 'NVIDIA H100 80GB HBM3' or 'cpu'."""
    device = jax.devices()[0]
    return device.device_kind if device.platform != "cpu" else f"cpu ({device.device_kind})"


def git_commit() -> str:
    """The checkout's commit (with '-dirty' when it has uncommitted changes), or 'unknown'.

    ``MJX_HARVEST_COMMIT`` names it where the code runs from a copy without ``.git``.
    """
    if os.environ.get("MJX_HARVEST_COMMIT"):
        return os.environ["MJX_HARVEST_COMMIT"]
    root = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def _project_relative(script: Path) -> str:
    """``script`` relative to the project root above it (the folder with pyproject.toml)."""
    for folder in script.parents:
        if (folder / "pyproject.toml").exists():
            return str(script.relative_to(folder))
    return script.name


def command_line() -> str:
    """This process's command as a person would type it."""
    program = Path(sys.argv[0]).name
    if program == "__main__.py":
        program = f"python -m {Path(sys.argv[0]).parent.name}"
    elif program.endswith(".py"):
        program = f"python {_project_relative(Path(sys.argv[0]).resolve())}"
    return " ".join([program, *(shlex.quote(a) for a in sys.argv[1:])])


def provenance() -> dict[str, str]:
    """``{"device", "date", "commit", "command"}`` of this process."""
    return {
        "device": device_name(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "commit": git_commit(),
        "command": command_line(),
    }


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """Writes ``payload`` as indented JSON, creating the folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2) + "\n")
