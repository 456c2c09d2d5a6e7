"""Small validators shared by the file readers (robot files, scenes, policy libraries)."""

from __future__ import annotations

import math
from typing import Any

from tensegrity_roll.onboard.core.errors import TensegrityError


def finite_number(value: Any, where: str, error: type[TensegrityError] = TensegrityError) -> float:
    """`value` as a finite float, or `error` naming `where`."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise error(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise error(f"{where}: must be finite")
    return number
