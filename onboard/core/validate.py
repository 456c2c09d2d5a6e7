"""Small validators shared by the file readers (robot files, scenes, policy libraries)."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from typing import Any

from tensegrity_roll.onboard.core.errors import TensegrityError


def finite_number(value: Any, where: str, error: type[TensegrityError] = TensegrityError) -> float:
    """`value` as a finite float, or `error` naming `where` (a boolean is no number, though Python
    reads True as 1)."""
    if isinstance(value, bool):
        raise error(f"{where}: expected a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise error(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise error(f"{where}: must be finite")
    return number


def only_known_fields(mapping: Mapping[str, Any], allowed: frozenset[str], where: str,
                      error: type[TensegrityError] = TensegrityError) -> None:  # fmt: skip
    """`error` naming the first field of `mapping` not in `allowed` (and the likely intended one)."""
    for key in mapping:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(sorted(allowed))})"
            raise error(f"{where}: unknown field {key!r}{hint}")


COORDINATE_LIMIT = 1e3  # m: a goal or position this far from the start is a typo, not a plan


def number_in(value: Any, where: str, low: float, high: float, unit: str = "",
              error: type[TensegrityError] = TensegrityError) -> float:  # fmt: skip
    """`value` as a finite float in [low, high] (`unit` for the message, e.g. " m"), or `error` naming `where`."""
    number = finite_number(value, where, error)
    if not low <= number <= high:
        raise error(f"{where}: {number:g}{unit} is outside [{low:g}, {high:g}]{unit}")
    return number


def point(value: Any, where: str, error: type[TensegrityError] = TensegrityError) -> tuple[float, float]:
    """`value` ([x, y], m) as a point within ±`COORDINATE_LIMIT` m of the origin, or `error` naming `where`."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise error(f"{where} must be [x, y] in metres")
    limit = COORDINATE_LIMIT
    x, y = (number_in(v, f"{where}[{i}]", -limit, limit, " m", error) for i, v in enumerate(value))
    return x, y
