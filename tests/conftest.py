"""Shared test setup: keep rerun's analytics and viewer files out of the home folder; the
factories every folder uses (tests/support/factories.py) as fixtures."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable

import factories
import pytest

from ethogram.sim.percept import Sensed

_home = tempfile.mkdtemp(prefix="ethogram-tests-")
for var in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME"):
    os.environ.setdefault(var, os.path.join(_home, var.lower()))
os.environ.setdefault("RERUN_ANALYTICS", "0")
# Ray (the experiment executor's tests): no usage statistics, and no token written to ~/.ray for
# the local test instances. Set before anything imports ray, which reads them at import.
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
os.environ.setdefault("RAY_AUTH_MODE", "disabled")


# The helpers as fixtures (test modules cannot import a conftest under importlib mode); each
# folder's conftest adds make_percept and ctx bound to its road.
@pytest.fixture(name="sense")
def _sense() -> Callable[..., Sensed]:
    return factories.sense


@pytest.fixture(name="obj")
def _obj() -> Callable[..., Sensed]:
    return factories.obj
