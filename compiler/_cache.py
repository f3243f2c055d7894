"""Where cellsynth keeps what it can rebuild: ``$XDG_CACHE_HOME/cellsynth``."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir"]


def cache_dir() -> Path:
    """Where built benchmark harnesses and exact-synthesis results are kept:
    ``$XDG_CACHE_HOME/cellsynth`` (by default ``~/.cache/cellsynth``), as the XDG
    base-directory convention has it. Deleting it costs only time."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cellsynth"
