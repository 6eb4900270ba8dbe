"""Plugins: motor schemas, triggers and assemblages from other packages.

A plugin is a Python module that registers entries with the same decorators the library uses
(:func:`ethogram.assemblages.motor_schema`, :func:`ethogram.triggers.trigger`,
:func:`ethogram.assemblages.assemblage_kind`). Its entries get the same parameter validation, error
messages (did-you-mean included), JSON Schema and reference documentation as the built-ins.

Two ways in, never from a mission file (a mission file can never import code):

- **Entry points**: a package declares, in its ``pyproject.toml``,

  .. code-block:: toml

      [project.entry-points."ethogram.plugins"]
      demo = "ethogram_demo"            # a module to import, or "module:function" to call

  and every ``ethogram`` command and ``ethogram.load`` load it once installed.
- **Explicitly**: ``ethogram --plugin MODULE COMMAND ...`` (repeatable) imports ``MODULE``, for
  plugins that are not installed as packages (a file next to the mission, on ``PYTHONPATH``).

A plugin entry whose name is taken is an error that names both sources
(``trigger 'Near' from plugin 'demo' (ethogram_demo) clashes with 'Near' from ethogram``); a
plugin that cannot be imported is an error that names it. Both exit with code 2.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterable
from types import ModuleType
from typing import Any

from ethogram.errors import BadInput
from ethogram.sim.registry import RegistryClash, registering_from

__all__ = ["GROUP", "PluginError", "load_plugins", "loaded"]

#: The entry-point group plugins declare themselves in.
GROUP = "ethogram.plugins"

_done: dict[str, str] = {}  # what was loaded, by key, with its source
_entry_points_loaded = False


class PluginError(BadInput):
    """A plugin that cannot be loaded or whose entries clash (exit code 2)."""


def loaded() -> dict[str, str]:
    """The plugins loaded so far: module or entry point, and the source its entries carry."""
    return dict(_done)


def loaded_modules() -> tuple[str, ...]:
    """The ``--plugin`` modules loaded so far, in order: what a run that must be repeated
    elsewhere (a worker, a resumed session or experiment) has to load again. Installed plugins
    load by themselves."""
    return tuple(k.split(" ", 1)[1] for k in _done if k.startswith("module "))


def _load(key: str, source: str, target: str) -> None:
    module, _, attr = target.partition(":")
    with registering_from(source):
        try:
            obj: object = importlib.import_module(module)
            if attr:
                for part in attr.split("."):
                    obj = getattr(obj, part)
                if not isinstance(obj, ModuleType) and callable(obj):
                    obj()
        except RegistryClash as e:
            raise PluginError(str(e)) from None
        except ModuleNotFoundError as e:
            raise PluginError(f"{source}: cannot import {e.name!r} ({e})") from None
        except Exception as e:  # the plugin's own failure
            raise PluginError(f"{source}: failed to load: {type(e).__name__}: {e}") from None
    _done[key] = source


def _declared(groups: tuple[str, ...]) -> set[str]:
    """The entry-point ``groups`` an installed distribution may declare: a look at the
    ``entry_points.txt`` of each ``*.dist-info`` and ``*.egg-info`` folder on ``sys.path``,
    where :mod:`importlib.metadata` finds them, for each group's name. Where that cannot tell (a
    zip on the path, a finder of distributions other than the standard one), every group may
    be. A command without plugins then skips reading every distribution's metadata; with one,
    :mod:`importlib.metadata` finds it as before."""
    import importlib.machinery

    every = set(groups)
    standard = (importlib.machinery.PathFinder,)
    for finder in sys.meta_path:
        if hasattr(finder, "find_distributions") and finder not in standard:
            return every
    needles = {g: g.encode() for g in groups}
    found: set[str] = set()
    for entry in sys.path:
        folder = entry or "."
        if not os.path.isdir(folder):
            if os.path.exists(folder):  # a zip of packages: importlib.metadata reads it
                return every
            continue
        try:
            names = os.listdir(folder)
        except OSError:
            continue
        egg = folder.lower().endswith(".egg")
        for name in names:
            low = name.lower()
            if not (low.endswith((".dist-info", ".egg-info")) or (egg and low == "egg-info")):
                continue
            try:
                with open(os.path.join(folder, name, "entry_points.txt"), "rb") as f:
                    text = f.read()
            except OSError:
                continue
            found.update(g for g, b in needles.items() if b in text)
            if found == every:
                return every
    return found


#: The entry-point group pydantic finds its plugins in (pydantic.plugin._loader).
PYDANTIC_GROUP = "pydantic"


def _no_pydantic_plugins() -> None:
    """No installed distribution declares a pydantic plugin: give pydantic the empty set of
    plugins its own search would find, before it makes that search (reading every installed
    distribution's metadata, a few milliseconds of every command) as it builds its first
    validator. Only where pydantic has not searched yet and keeps what it found where pydantic
    2 does; anything else is left to pydantic."""
    try:
        from pydantic.plugin import _loader
    except ImportError:
        return
    if (
        getattr(_loader, "_plugins", {}) is None
        and getattr(_loader, "_loading_plugins", True) is False
    ):
        _loader._plugins = {}


def load_plugins(modules: Iterable[str] = (), *, entry_points: bool = True) -> list[str]:
    """Load the installed plugins (once) and the ``modules`` given; returns what was loaded
    now. Loading the same plugin again does nothing."""
    global _entry_points_loaded
    # The built-ins register first, as ethogram's own: imported for the first time inside a
    # plugin's registering_from block (a plugin importing ethogram.triggers), they would be
    # counted as that plugin's.
    import ethogram.assemblages
    import ethogram.triggers  # noqa: F401

    now = []
    if entry_points and not _entry_points_loaded:
        _entry_points_loaded = True
        declared = _declared((GROUP, PYDANTIC_GROUP))
        if PYDANTIC_GROUP not in declared:
            _no_pydantic_plugins()
        found: Iterable[Any] = ()
        if GROUP in declared:
            import importlib.metadata

            found = importlib.metadata.entry_points(group=GROUP)
        for ep in sorted(found, key=lambda e: e.name):
            key = f"entry point {ep.name}"
            if key in _done:
                continue
            dist = f", from {ep.dist.name} {ep.dist.version}" if ep.dist is not None else ""
            _load(key, f"plugin '{ep.name}' ({ep.value}{dist})", ep.value)
            now.append(ep.name)
    for m in modules:
        key = f"module {m}"
        if key in _done:
            continue
        if not m or m.startswith(".") or any(not p.isidentifier() for p in m.split(".")):
            raise PluginError(f"--plugin {m}: expected a module name such as my_schemas")
        _load(key, f"--plugin {m}", m)
        now.append(m)
    return now
