"""Where a run's log goes: a name reserved before the first tick, written as ``NAME.partial`` under an
exclusive lock, moved into place only when finalised.

A run never silently replaces a log: an existing ``NAME`` or ``NAME.partial`` (another run writing it,
or the remains of a killed run, kept for ``simpilot recover``) makes it take the next free name
``STEM-1.mcap``, ``STEM-2.mcap``, ...; with ``overwrite`` it replaces ``NAME``, and is refused while
another run holds the lock on ``NAME.partial``. The target is checked first: not a directory, not a
file the run reads, not an existing file that is not an MCAP, in a folder it can write.
"""

from __future__ import annotations

import errno
import fcntl
import os
from pathlib import Path

from ..errors import SimulationError

MCAP_MAGIC = b"\x89MCAP0\r\n"
PARTIAL_SUFFIX = ".partial"
LOG_SUFFIX = ".mcap"


def partial_of(path: Path) -> Path:
    return path.with_name(path.name + PARTIAL_SUFFIX)


def _numbered(path: Path, i: int) -> Path:
    return path if i == 0 else path.with_name(f"{path.stem}-{i}{path.suffix}")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def _check_replaceable(path: Path) -> None:
    """An existing target must be an MCAP this process may write (read-only and immutable files are
    refused now, not after the run)."""
    if not os.access(path, os.W_OK):
        raise SimulationError(f"{path}: cannot be replaced (read-only or immutable)")
    with open(path, "rb") as fh:
        if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise SimulationError(f"{path}: exists and is not an MCAP log; refusing to replace it")


def sync_folder(folder: Path) -> None:
    """Make a rename in `folder` durable (a power loss keeps it)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def place(source: Path, path: Path, own: Path | None = None) -> Path:
    """Move `source` to `path`, or to the next free name if a file or another run's ``.partial`` (not
    `own`) holds it; never replaces a file. Returns where it went."""
    for i in range(10_000):
        target = _numbered(path, i)
        partial = partial_of(target)
        if partial != own and partial.exists():
            continue
        try:
            os.link(source, target)  # fails if the name is taken
        except FileExistsError:
            continue
        except OSError as exc:
            if exc.errno not in (errno.EPERM, errno.ENOTSUP):
                raise
            if target.exists():
                continue
            os.replace(source, target)  # a file system without hard links
        else:
            os.unlink(source)
        return target
    raise SimulationError(f"{source}: no free name to move the finished log to")


class LogTarget:
    """A reserved log name: `file` is the open, locked ``.partial``; `commit()` moves it into place."""

    def __init__(self, path: Path, fd: int, overwrite: bool):
        self.path, self.partial, self.overwrite = path, partial_of(path), overwrite
        self.file = os.fdopen(fd, "wb")

    @classmethod
    def reserve(cls, path: str | Path, *, overwrite: bool = False, inputs: tuple[Path, ...] = ()) -> "LogTarget":
        path = Path(path)
        if path.name in ("", ".", ".."):
            raise SimulationError(f"log path {str(path)!r} names no file")
        if path.is_dir():
            raise SimulationError(f"{path}: is a directory; give a file name for the log")
        for source in inputs:
            if _same_file(path, source):
                raise SimulationError(f"{path}: is an input of this run; give the log another name")
        if path.suffix != LOG_SUFFIX:
            raise SimulationError(f"{path}: a log's name ends in {LOG_SUFFIX}")
        if path.exists() and not path.is_file():
            raise SimulationError(f"{path}: exists and is not a regular file")
        blocking = next((p for p in path.parents if p.exists() and not p.is_dir()), None)
        if blocking is not None:
            raise SimulationError(f"{path}: {blocking} is a file, not a folder")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SimulationError(f"{path.parent}: cannot create the log folder: {exc.strerror}") from None
        if not os.access(path.parent, os.W_OK | os.X_OK):
            raise SimulationError(f"{path.parent}: the log folder is not writable")
        for i in range(10_000):
            candidate = _numbered(path, i)
            if candidate.is_dir() or (candidate.exists() and not candidate.is_file()):
                continue
            if candidate.exists():
                if not overwrite:
                    continue
                _check_replaceable(candidate)
            reserved = cls._lock(candidate, overwrite)
            if reserved is not None:
                return reserved
        raise SimulationError(f"{path}: no free log name among {path.stem}-1 .. -9999{path.suffix}")

    @classmethod
    def _lock(cls, path: Path, overwrite: bool) -> "LogTarget | None":
        """Create and lock ``path.partial`` (None: taken, try the next name)."""
        partial = partial_of(path)
        flags = os.O_WRONLY | os.O_CREAT | (0 if overwrite else os.O_EXCL) | getattr(os, "O_CLOEXEC", 0)
        try:
            fd = os.open(partial, flags, 0o644)
        except FileExistsError:
            return None
        except OSError as exc:
            raise SimulationError(f"{partial}: cannot create the log: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise SimulationError(f"{path}: another simpilot run is writing this log ({partial.name}); "
                                  "wait for it or give another --log") from None
        try:  # the file locked must still be the one at that name (not a log just renamed into place)
            same = os.path.samestat(os.fstat(fd), os.stat(partial))
        except FileNotFoundError:
            same = False
        if not same:
            os.close(fd)
            return cls._lock(path, overwrite)
        if os.fstat(fd).st_size:  # only with overwrite: a killed run's remains are not thrown away
            os.close(fd)
            raise SimulationError(f"{partial}: holds what a killed run logged; `simpilot recover {partial}` "
                                  "finalises it, or remove it")
        return cls(path, fd, overwrite)

    def commit(self) -> Path:
        """Close the finalised ``.partial`` and move it to its name (without `overwrite`, the next free
        one if a log took the name meanwhile); returns where it went. The lock is held until it is
        there."""
        self.file.flush()
        os.fsync(self.file.fileno())  # a log under its final name is on the disk whole
        try:
            path = self._move()
        finally:
            self.file.close()
        sync_folder(path.parent)
        return path

    def _move(self) -> Path:
        if self.overwrite:
            os.replace(self.partial, self.path)
            return self.path
        self.path = place(self.partial, self.path, own=self.partial)
        return self.path

    def discard(self) -> None:
        """Remove the unfinished log, then release its name (unlinked under the lock: no other run can
        have taken the name meanwhile)."""
        try:
            self.partial.unlink(missing_ok=True)
        finally:
            self.file.close()

    def release(self) -> None:
        """Keep what is written (`simpilot recover` finalises it) and release the name."""
        self.file.close()
