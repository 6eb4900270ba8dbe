"""Shared test setup: keep rerun's analytics and viewer files out of the home folder."""

from __future__ import annotations

import os
import tempfile

_home = tempfile.mkdtemp(prefix="ethogram-tests-")
for var in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME"):
    os.environ.setdefault(var, os.path.join(_home, var.lower()))
os.environ.setdefault("RERUN_ANALYTICS", "0")
