"""The project's own MJCF models and task scenes (``assets/`` in the repository)."""

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent


def asset_path(*parts: str) -> Path:
    """Path of a file under ``assets/``, e.g. ``asset_path("fr3", "fr3.xml")``.

    Raises FileNotFoundError naming the folder searched when the file does not exist.
    """
    path = ASSETS_DIR.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"no asset {'/'.join(parts)!r} under {ASSETS_DIR}")
    return path
