"""The per-user folder for the emulator's ports: `{runtime}` at the start of a run config's port.

A port (`hal.port`, `imu.port`) written `{runtime}/NAME` is resolved when the config is loaded
(`run`, `emulate`, `hw`), to NAME in the first of:

1. `$TENSEGRITY_RUNTIME_DIR`, an absolute path (`~` expanded); set it differently for two
   emulate + run pairs of one user;
2. `$XDG_RUNTIME_DIR/tensegrity` (the login session's own folder, e.g. /run/user/UID), when that
   is an absolute path to a folder this user owns and can write (else it is passed over);
3. `tensegrity-UID` in the temporary folder (`tempfile.gettempdir()`, usually /tmp).

The folder is made (mode 0700) when missing and must then be a real folder (not a symlink) of
this user's that no one else can write to, else a one-line error: two users never share a port
path, and no other user can put a device where a run looks for one. The shipped configs' ports
are written this way; a robot's config names its real ports (/dev/ttyACM0) and never gets here.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tensegrity_roll.onboard.core.errors import TensegrityError

TOKEN = "{runtime}"
ENV = "TENSEGRITY_RUNTIME_DIR"


def runtime_folder(environ: Mapping[str, str] = os.environ) -> Path:
    """This user's folder for emulator ports (see the module docstring), made and checked."""
    if environ.get(ENV):
        folder = Path(environ[ENV]).expanduser()
        if not folder.is_absolute():  # emulate and run started in two folders would find two different ones
            raise TensegrityError(f"{ENV} must be an absolute path, got {environ[ENV]!r}")
    elif _own_session_folder(environ.get("XDG_RUNTIME_DIR", "")):
        folder = Path(environ["XDG_RUNTIME_DIR"]) / "tensegrity"
    else:
        folder = Path(tempfile.gettempdir()) / f"tensegrity-{os.getuid()}"
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = os.lstat(folder)
    except OSError as error:
        raise TensegrityError(f"cannot make the runtime folder {str(folder)!r}: {error.strerror} "
                              f"(set {ENV} to a folder of your own)") from None
    problem = None
    if not stat.S_ISDIR(info.st_mode):
        problem = "it is not a folder (a symlink or a file)"
    elif info.st_uid != os.getuid():
        problem = f"it belongs to user id {info.st_uid}, not to you ({os.getuid()})"
    elif info.st_mode & 0o022:
        problem = "others can write to it"
    if problem:
        raise TensegrityError(f"runtime folder {str(folder)!r} is not safe for device ports: {problem} "
                              f"(set {ENV} to a folder of your own)")  # fmt: skip
    return folder


def _own_session_folder(value: str) -> bool:
    """Whether `value` (XDG_RUNTIME_DIR) is usable as the XDG spec asks: an absolute path to a folder
    of this user's that this user can write (after `su` without `-` it is still the other user's)."""
    if not (value and os.path.isabs(value)):
        return False
    try:
        info = os.stat(value)
    except OSError:
        return False
    return stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid() and os.access(value, os.W_OK)


def resolve_ports(section: Any) -> Any:
    """A run config's `hal:` or `imu:` mapping with a `port` of `{runtime}/NAME` resolved to NAME
    in `runtime_folder()`; anything else as it is (the backend registry checks it)."""
    port = section.get("port") if isinstance(section, Mapping) else None
    if not (isinstance(port, str) and port.startswith(f"{TOKEN}/")):
        return section
    return {**section, "port": str(runtime_folder() / port[len(TOKEN) + 1 :])}
