"""Crash-safe file writes: write a temporary file in the same folder, fsync, then rename.

The file gets the permissions a plain `open(path, "w")` would give (0666 less the umask), or keeps
those of the file it replaces. Temporary files a killed writer left behind (`.NAME.*.tmp`, older
than `STALE_AFTER` s, so a concurrent writer's is never touched) are removed at the next write.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import time
from pathlib import Path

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


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Replace `path` with `text` so that a crash leaves either the old or the new file whole."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    mode = _mode_for(target)
    handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
            stream.flush()
            os.fchmod(stream.fileno(), mode)
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    directory = os.open(target.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)
