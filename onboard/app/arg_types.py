"""argparse types that refuse, in the parser's one line (exit status 2), a number no computation
could use: a negative seed, a count too large for memory. Standard library only (building a
subcommand's parser imports no numpy), so every command can share them, e.g.
`parser.add_argument("--seed", type=SEED, ...)`.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable

SEED_MAX = 2**63 - 1  # numpy.random.default_rng takes any non-negative int; this keeps JSON exact


def int_in(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: an int in [`low`, `high`] (None: no top), else the parser's one-line error."""

    def count(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
        if high is None and value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        if high is not None and not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be an integer in [{low}, {high}], got {value}")
        return value

    return count


SEED = int_in(0, SEED_MAX)


def at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type: an int ≥ `minimum` (a count of workers, generations, ...)."""
    return int_in(minimum)


def positive(text: str) -> float:
    """An argparse type: a finite number > 0 (seconds, metres, ...), else the parser's one-line error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number greater than 0, got {text}")
    return value


def max_workers() -> int:
    """The most worker processes a command accepts: 4 × the machine's CPUs."""
    return 4 * (os.cpu_count() or 1)
