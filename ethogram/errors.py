"""ethogram's errors, in one place: the root of the tree and the front layer's own.

Every error ethogram raises derives from :class:`EthogramError` (defined in the bottom layer,
:mod:`ethogram.sim.errors`, so that every layer can derive from it), through one of two branches:
:class:`UserError` (the input: exit code 2) and :class:`InternalError` (exit code 1). This
module re-exports the root and the branches and defines the front layer's errors;
docs/api.md ("Errors") draws the whole tree.
"""

from __future__ import annotations

from ethogram.sim.errors import EthogramError, InternalError, UserError

__all__ = ["BadInput", "EthogramError", "InternalError", "RecordingError", "UserError"]


class BadInput(UserError):
    """A flag, a path or a request that cannot be honoured as given (exit code 2). Its text is
    one problem; a subclass that finds several at once gives one per line (:meth:`lines`)."""


class RecordingError(BadInput):
    """A recording that cannot be made or shown (no display, no viewer binary, a bad path)."""
