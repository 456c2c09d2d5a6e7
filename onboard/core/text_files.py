"""Reading the text files a user names (robots, lengths, scenes, libraries, run configs)."""

from __future__ import annotations

import os
from pathlib import Path

from tensegrity_roll.onboard.core.errors import TensegrityError


def read_text(path: str | os.PathLike, what: str = "file", error: type[TensegrityError] = TensegrityError) -> str:
    """The UTF-8 text of `path`, or `error` with one line saying what is wrong: missing, a
    directory, unreadable, or not text (binary bytes)."""
    file = Path(path)
    name = f"{what} {str(file)!r}"
    if file.is_dir():
        raise error(f"{name} is a directory, not a file")
    if not file.exists():
        raise error(f"{name} does not exist")
    try:
        data = file.read_bytes()
    except OSError as failure:
        raise error(f"{name} cannot be read: {failure.strerror or failure}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as failure:
        raise error(f"{name} is not UTF-8 text (byte 0x{data[failure.start]:02x} at offset {failure.start})") from None
