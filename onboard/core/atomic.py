"""Crash-safe file writes: write a temporary file in the same folder, fsync, then rename.

The file gets the permissions a plain `open(path, "w")` would give (0666 less the umask), or keeps
those of the file it replaces. Temporary files a killed writer left behind (`.NAME.*.tmp`, older
than `STALE_AFTER` s, so a concurrent writer's is never touched) are removed at the next write.

A target that cannot be written (a read-only folder, a folder where the file should be, a file
where a folder should be) raises `TensegrityError("cannot write PATH: reason")`, which the command
line prints as one line (status 2). `writable_folder` and `writable_file` check a target up front,
before a long job whose results would otherwise be lost at the end.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from tensegrity_roll.onboard.core.errors import TensegrityError

STALE_AFTER = 60.0  # s: a temporary file this old belongs to no live writer


def _mode_for(target: Path) -> int:
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def remove_stale_temporaries(target: Path, now: float | None = None) -> list[Path]:
    """Delete `target`'s leftover temporary files older than STALE_AFTER s; the ones removed."""
    now = time.time() if now is None else now
    removed = []
    for leftover in target.parent.glob(f".{target.name}.*.tmp"):
        with contextlib.suppress(FileNotFoundError):
            if now - leftover.stat().st_mtime > STALE_AFTER:
                leftover.unlink()
                removed.append(leftover)
    return removed


def refused(path: str | os.PathLike, reason: str, option: str = "") -> TensegrityError:
    """The one-line error 'OPTION: cannot write PATH: reason' (without 'OPTION: ' when none is given)."""
    return TensegrityError(f"{option + ': ' if option else ''}cannot write {str(path)!r}: {reason}")


def cannot_write(path: str | os.PathLike, error: OSError, option: str = "") -> TensegrityError:
    """`refused` for the OSError that refused `path`, its reason naming the ancestor that is a file
    when one is (the OS says only 'Not a directory')."""
    reason = error.strerror or str(error)
    for ancestor in Path(path).parents:
        if ancestor.exists():
            if not ancestor.is_dir():
                reason = f"{str(ancestor)!r} is a file, not a folder"
            break
    return refused(path, reason, option)


def writable_folder(path: str | os.PathLike, option: str = "") -> Path:
    """`path` as a folder (made as needed) in which a file can be created, checked by creating and
    removing one; TensegrityError naming `option` and the reason when it cannot."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise refused(folder, "it is a file, not a folder", option)
    return _takes_files(folder, folder, option)


def writable_file(path: str | os.PathLike, option: str = "") -> Path:
    """`path` as a file that `write_atomic` can write: not a folder, its folder writable (made as
    needed); TensegrityError naming `option`, `path` and the reason when not."""
    target = _not_a_folder(Path(path), option)
    _takes_files(target.parent, target, option)
    return target


def _takes_files(folder: Path, named: Path, option: str) -> Path:
    """`folder`, made as needed, once a file was created and removed in it; else `cannot_write(named)`."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        handle, probe = tempfile.mkstemp(prefix=".write-check.", suffix=".tmp", dir=folder)
        os.close(handle)
        os.unlink(probe)
    except OSError as error:
        raise cannot_write(named, error, option) from None
    return folder


def _not_a_folder(target: Path, option: str = "") -> Path:
    if target.is_dir():
        raise refused(target, "it is a folder, not a file", option)
    return target


def write_atomic(path: str | os.PathLike, write: Callable[[BinaryIO], object]) -> Path:
    """Replace `path` with what `write(stream)` writes to a binary stream, so that a crash leaves
    either the old or the new file whole; the path written. TensegrityError when it cannot be."""
    target = _not_a_folder(Path(path))
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(target)
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as error:
        raise cannot_write(target, error) from None
    mode = _mode_for(target)
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream)
            stream.flush()
            os.fchmod(stream.fileno(), mode)
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise cannot_write(target, error) from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    directory = os.open(target.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)
    return target


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Replace `path` with `text` (UTF-8) so that a crash leaves either the old or the new file whole."""
    write_atomic(path, lambda stream: stream.write(text.encode("utf-8")))
