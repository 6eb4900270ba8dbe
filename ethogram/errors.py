"""Errors of the front layer that are the user's input, not a fault: the CLI exits 2 on them."""

from __future__ import annotations

__all__ = ["BadInput"]


class BadInput(Exception):
    """A flag, a path or a request that cannot be honoured as given (exit code 2)."""
