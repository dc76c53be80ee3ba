"""Where the stack's configuration lives: the source tree's config/ (editable installs) or the ament share."""

from __future__ import annotations

import os
import sys
from pathlib import Path

_REPO_CONFIG = Path(__file__).resolve().parents[3] / "config"


def config_file(name: str) -> Path:
    """Path of config/<name>: the repository's when present, else share/compass_bringup/config/<name>."""
    if (_REPO_CONFIG / name).is_file():
        return _REPO_CONFIG / name
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / "compass_bringup" / "config" / name
        if candidate.is_file():
            return candidate
    return _REPO_CONFIG / name
