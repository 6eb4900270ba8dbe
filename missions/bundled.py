"""The missions shipped with ethogram: ``*.yaml`` files in this package's folder (package data).

Every command's parser names them in its help, so this module imports nothing beyond
:mod:`os` and :mod:`pathlib`: listing a folder through :mod:`importlib.resources` would import
it, its readers and :mod:`zipfile` at every start-up. The package is a folder on disk in every
install (wheel, editable, source tree), which the loader relies on anyway: it reads the files
by path.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["FOLDER", "bundled", "bundled_path"]

#: The folder that holds the bundled mission files.
FOLDER = os.path.dirname(os.path.abspath(__file__))


def bundled() -> list[str]:
    """Names of the missions shipped with ethogram, sorted."""
    return sorted(n[:-5] for n in os.listdir(FOLDER) if n.endswith(".yaml"))


def bundled_path(name: str) -> Path | None:
    """The file of the bundled mission ``name``, or ``None`` if there is no such mission."""
    p = os.path.join(FOLDER, f"{name}.yaml")
    return Path(p) if os.path.isfile(p) else None
