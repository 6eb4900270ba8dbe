"""The root of every ethogram error, and its two branches.

Every exception ethogram raises on purpose derives from :class:`EthogramError`, so
``except ethogram.EthogramError`` catches all of them and nothing else. Below it:

- :class:`UserError`: the user's input cannot be used as given: a mission file, an override, a
  flag, a path, a folder, a checkpoint, a plugin. The command line prints its message and exits
  with code 2 (:attr:`EthogramError.exit_code`).
- :class:`InternalError`: ethogram itself could not go on with good input (a run that produced
  a non-finite value, a recording writer that stopped): exit code 1.

Any other exception that escapes is a bug: exit code 1, one line, ``--debug`` for the traceback.
docs/api.md draws the whole tree, with every class and where it lives.

The module sits in the bottom layer (``sim``) and imports nothing of ethogram, so every layer
above can derive its errors from it.
"""

from __future__ import annotations

import re
from typing import ClassVar

__all__ = ["EthogramError", "InternalError", "UserError", "one_line"]


class EthogramError(Exception):
    """The root of every ethogram error. :attr:`exit_code` is what the command line exits with;
    :meth:`lines` is the message as the command line prints it, one problem a line."""

    #: The command line's exit code for this error.
    exit_code: ClassVar[int] = 1
    #: Whether each of :meth:`lines` names its own place and severity (a mission's
    #: ``file:line:col: error: ...``), so the command line prints it as it is; otherwise it
    #: prints ``ethogram COMMAND: error: LINE``.
    located: ClassVar[bool] = False

    def lines(self) -> list[str]:
        """The problems, one per line, each fit for one line (a value's line breaks escaped)."""
        return [one_line(str(self))]


class UserError(EthogramError):
    """The input cannot be used as given (a mission file, a flag, a path, a checkpoint, a
    plugin): the message says what was expected and what was found. Exit code 2."""

    exit_code: ClassVar[int] = 2


class InternalError(EthogramError):
    """ethogram could not go on with input that was good (a run that diverged, a recording
    writer that stopped). Exit code 1, the message on one line."""


_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")
_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def one_line(text: str, limit: int | None = None) -> str:
    """``text`` fit for one line of a message: line breaks and other control characters
    escaped (``\\n``, ``\\x0b``), and, past ``limit`` characters, its middle left out."""
    out = _CONTROL.sub(lambda m: _ESCAPES.get(m.group()) or _escape(m.group()), text)
    if limit is not None and len(out) > limit:
        keep = limit - 5
        out = f"{out[: keep * 2 // 3]} ... {out[-(keep - keep * 2 // 3) :]}"
    return out


def _escape(c: str) -> str:
    n = ord(c)
    return f"\\x{n:02x}" if n <= 0xFF else f"\\u{n:04x}"
