"""Files found by name: a shipped run config or scene is named without its folder or suffix.

`find(kind, text)`: `text` is a path to an existing file, or the name of a file shipped in the
package's `configs/` (run configs) or `scenes/` folder (with or without `.yaml`). Shipped files
are package data, so names work from an installed wheel too.
"""

from __future__ import annotations

from pathlib import Path

from tensegrity_roll.onboard.core.errors import TensegrityError

FOLDERS = {"config": Path(__file__).resolve().parent / "configs",
           "scene": Path(__file__).resolve().parent / "scenes"}  # fmt: skip


def shipped(kind: str) -> list[str]:
    """Names of the shipped files of `kind` ('config' or 'scene')."""
    return sorted(p.stem for p in FOLDERS[kind].glob("*.yaml"))


def find(kind: str, text: str) -> Path:
    """The file `text` names; TensegrityError listing the shipped names when there is none."""
    path = Path(text)
    if path.is_file():
        return path
    shipped_file = FOLDERS[kind] / (text if text.endswith(".yaml") else f"{text}.yaml")
    if "/" not in text and shipped_file.is_file():
        return shipped_file
    if path.is_dir():
        raise TensegrityError(f"{kind} {text!r} is a directory, not a file")
    raise TensegrityError(f"{kind} {text!r}: no such file and no shipped {kind} of that name "
                          f"(shipped: {', '.join(shipped(kind))})")  # fmt: skip
