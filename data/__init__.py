"""Package data for palp: rig geometry, tissue-model meshes and scenarios.

Files are found with :func:`path`, which works from a source checkout and an installed wheel.
"""
from importlib import resources
from pathlib import Path


def path(*parts: str) -> Path:
    """Absolute path of a shipped data file, e.g. ``path("scenarios", "quick.toml")``."""
    return Path(str(resources.files(__name__).joinpath(*parts)))
