"""The files ethogram writes and reads back: atomic writes, bounded reads, locked output folders.

- :func:`atomic_write` writes a file so that a crash (or a full disk) leaves either the old file
  or the new one, never a torn one: a temporary file beside it, fsync, rename.
- :func:`read_back` reads a file ethogram wrote (a checkpoint, a results table) and refuses what
  is not a regular file (a FIFO would block for ever, ``/dev/zero`` never ends) or is larger than
  :data:`MAX_READ_BYTES`.
- :func:`claim_folder` makes an output folder ready before any work: it creates it, checks that a
  file can be written in it, and locks it (``flock`` on :data:`LOCK_NAME` inside it) so that a
  second command writing the same folder refuses at once instead of mixing its files with the
  first one's. The lock belongs to the process: it ends when the process ends, however it ends
  (a ``kill -9`` leaves no stale lock), and processes forked from it do not hold it.

Every failure is a :class:`FileError` naming the path and the reason; the command line exits 2 on
it.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from ethogram.sim.errors import UserError

__all__ = [
    "LOCK_NAME",
    "MAX_READ_BYTES",
    "FileError",
    "FolderClaim",
    "atomic_write",
    "claim_folder",
    "claimed",
    "command_line",
    "make_folder",
    "read_back",
]

#: The largest file ethogram reads back (a checkpoint, a results table): 1 GiB.
MAX_READ_BYTES = 1 << 30
#: The lock file inside an output folder (it stays; only a live process holds its lock).
LOCK_NAME = ".ethogram.lock"

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: output folders are not locked there
    fcntl = None  # type: ignore[assignment]


class FileError(UserError, OSError):
    """A file or folder that cannot be written or read back as ethogram needs: a full disk, a
    folder that cannot be created or written, one another command is writing, a checkpoint that
    is not a regular file. ``str()`` is ``PATH: reason``."""

    def __init__(self, path: str | Path, reason: str, code: int | None = None) -> None:
        super().__init__(code or 0, reason, str(path))
        self.path = str(path)
        self.reason = reason

    def __str__(self) -> str:
        return f"{self.path}: {self.reason}"

    def __reduce__(self) -> tuple:  # picklable (it may cross a process boundary)
        return (type(self), (self.path, self.reason, self.errno or None))


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()


def atomic_write(path: Path, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` so a crash leaves either the old file or the new
    one. Raises :class:`FileError` (the old file is kept, the temporary one removed) when the
    file cannot be written: a full disk, a folder that is not writable."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as e:
        raise FileError(path, f"cannot write it: {_folder_reason(path.parent, e)}", e.errno) from e
    try:
        raw = data.encode("utf-8") if isinstance(data, str) else data
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, FileError):
            raise FileError(path, f"cannot write it: {_reason(e)}", e.errno) from e
        raise


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def read_back(path: Path, what: str = "file", limit: int = MAX_READ_BYTES) -> str:
    """The text of ``path``, a file ethogram wrote. Refuses, with a :class:`FileError`, what is
    not a regular file (a FIFO, a device, a folder; a symbolic link is followed and its target
    judged), a file larger than ``limit`` bytes (default :data:`MAX_READ_BYTES`) and one that is
    not UTF-8. ``what`` names the file in messages ("checkpoint")."""
    path = Path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)  # non-blocking: opening a FIFO must not wait for a writer
    except OSError as e:
        raise FileError(path, f"cannot read the {what}: {_reason(e)}", e.errno) from e
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FileError(path, f"the {what} is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > limit:
            raise FileError(
                path, f"the {what} is {st.st_size} bytes, more than the {limit} ethogram reads"
            )
        chunks, size = [], 0
        while size <= limit:  # never more than limit + 1 bytes, even if the file grows
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limit:
            raise FileError(path, f"the {what} is more than the {limit} bytes ethogram reads")
    except FileError:
        raise
    except OSError as e:
        raise FileError(path, f"cannot read the {what}: {_reason(e)}", e.errno) from e
    finally:
        os.close(fd)
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as e:
        raise FileError(path, f"the {what} is not UTF-8 text ({e.reason})") from None


# -- output folders ---------------------------------------------------------------------------
def _folder_reason(folder: Path, e: OSError) -> str:
    """Why ``folder`` cannot be created or written, in words: a parent that is a file, or the
    system's reason."""
    if e.errno in (errno.ENOTDIR, errno.EEXIST):
        for p in [folder, *folder.parents]:
            if p.exists() or p.is_symlink():
                if not p.is_dir():
                    return f"{p} is a file, not a folder"
                break
    return _reason(e)


def make_folder(path: Path, exist_ok: bool = True) -> Path:
    """Create the folder ``path`` and its parents; raises :class:`FileError` saying why not (a
    file in the way, a parent that is a file, no permission; ``errno`` ``EEXIST`` when it exists
    and ``exist_ok`` is false)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise FileError(path, "is a file, not a folder", errno.EEXIST)
    try:
        path.mkdir(parents=True, exist_ok=exist_ok)
    except FileExistsError as e:
        if path.exists() or path.is_symlink():
            raise FileError(path, "exists already", errno.EEXIST) from e
        reason = _folder_reason(path, e)  # a parent is a file
        raise FileError(path, f"cannot create the folder: {reason}", errno.ENOTDIR) from e
    except OSError as e:
        raise FileError(
            path, f"cannot create the folder: {_folder_reason(path, e)}", e.errno
        ) from e
    return path


class FolderClaim:
    """This process's hold on an output folder (see :func:`claim_folder`); a context manager.
    Claims of one folder in one process nest: the lock goes when the outermost is released."""

    def __init__(self, key: str, path: Path) -> None:
        self.key = key
        self.path = path
        self._released = False

    def release(self) -> None:
        if self._released:
            return
        self._released = True
        held = _held.get(self.key)
        if held is None:
            return
        fd, count = held
        if count > 1:
            _held[self.key] = (fd, count - 1)
            return
        del _held[self.key]
        with contextlib.suppress(OSError):
            os.close(fd)  # closing the last descriptor releases the flock

    def __enter__(self) -> FolderClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


#: The folders this process holds: their real path -> (lock file descriptor, claims).
_held: dict[str, tuple[int, int]] = {}


def _forget_in_child() -> None:
    """A forked child (a recording's writer, a pool worker) lets go of its copies of the lock
    descriptors, so a child that outlives this process does not keep the folders locked."""
    for fd, _ in _held.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _held.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)


def _holder(fd: int) -> str:
    """What the lock file says of the process that holds it. The holder writes its line just
    after it takes the lock, so a command that lost a race by microseconds may find the file
    still empty: read again for up to a second before saying "another process"."""
    for _ in range(50):
        with contextlib.suppress(OSError):
            text = os.pread(fd, 512, 0).decode("utf-8", "replace").strip()
            if text:
                return text.splitlines()[0]
        time.sleep(0.02)
    return "another process"


def claim_folder(path: Path, command: str = "ethogram") -> FolderClaim:
    """Make ``path`` ready to receive a command's outputs, before any work: create it (and its
    parents), check a file can be written in it, and lock it for this process. Raises
    :class:`FileError` with the path and the reason: a file in the way, a parent that is a file,
    a folder that is not writable, a folder another command holds (naming it: its process id,
    command and start time). ``command`` is what the lock file says of this process."""
    path = make_folder(Path(path))
    try:  # writable? (permissions, a read-only file system, quotas; root passes the mode bits)
        fd, probe = tempfile.mkstemp(prefix=".ethogram-probe-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise FileError(path, f"cannot write in this folder: {_reason(e)}", e.errno) from None
    key = os.path.realpath(path)
    held = _held.get(key)
    if held is not None:
        _held[key] = (held[0], held[1] + 1)
        return FolderClaim(key, path)
    lock = path / LOCK_NAME
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
    except OSError as e:
        raise FileError(lock, f"cannot open the folder's lock: {_reason(e)}", e.errno) from None
    if fcntl is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            who = _holder(fd)
            os.close(fd)
            raise FileError(
                path,
                f"in use by {who}; wait for it to end, or choose another folder",
                errno.EBUSY,
            ) from None
        except OSError:  # a file system without locks: go on unlocked
            pass
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    with contextlib.suppress(OSError):
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}, {command}, since {stamp}\n".encode(), 0)
    _held[key] = (fd, 1)
    return FolderClaim(key, path)


@contextlib.contextmanager
def claimed(path: Path | None, command: str = "ethogram") -> Iterator[None]:
    """:func:`claim_folder` for the length of a block (nothing when ``path`` is ``None``)."""
    if path is None:
        yield
        return
    with claim_folder(path, command):
        yield


def command_line() -> str:
    """This process's command, as the lock file records it (``ethogram experiment ...``)."""
    argv = [Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python", *sys.argv[1:]]
    if argv[0] in ("__main__.py", "-m", "-c"):
        argv[0] = "ethogram"
    text = " ".join(argv)
    return text if len(text) <= 200 else text[:197] + "..."
