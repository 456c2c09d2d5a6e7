"""Parsing and printing helpers shared by the subcommands (cable names, lengths files, JSON)."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.jsonable import jsonable
from tensegrity_roll.onboard.model.structure import Structure


def parse_pair(text: str, what: str = "cable") -> tuple[int, int]:
    """'I-J' (0-based node indices) as a pair of ints."""
    parts = str(text).split("-")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise TensegrityError(f"{what} {text!r} is not of the form I-J (0-based node indices)")
    return int(parts[0]), int(parts[1])


def cable_of(structure: Structure, text: str) -> int:
    """Index of the cable named 'I-J'."""
    i, j = parse_pair(text)
    return structure.cable_index(i, j)


def parse_assignment(structure: Structure, text: str) -> tuple[int, float]:
    """'I-J=METRES' as (cable index, length m)."""
    if "=" not in text:
        raise TensegrityError(f"{text!r} is not of the form I-J=METRES")
    name, value = text.split("=", 1)
    return cable_of(structure, name), parse_metres(value, f"length of cable {name}")


def parse_metres(text: Any, what: str) -> float:
    """A finite, non-negative number of metres."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise TensegrityError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise TensegrityError(f"{what}: {text!r} must be a finite, non-negative length in metres")
    return value


def read_data_file(path: str | Path) -> Any:
    """Parse a YAML or JSON file (JSON is YAML); TensegrityError when missing or malformed."""
    import yaml

    file = Path(path)
    if not file.is_file():
        raise TensegrityError(f"file {str(file)!r} does not exist")
    try:
        return yaml.safe_load(file.read_text(encoding="utf-8"))
    except yaml.YAMLError as error:
        first = str(error).splitlines()[0] if str(error) else "parse error"
        raise TensegrityError(f"file {str(file)!r} is not valid YAML or JSON: {first}") from None


def lengths_from_data(structure: Structure, data: Any, where: str) -> np.ndarray:
    """(C,) m from a list in cable order or a mapping {'I-J': metres} over the neutral."""
    lengths = structure.d_neutral.astype(float).copy()
    if isinstance(data, Mapping):
        for name, value in data.items():
            lengths[cable_of(structure, str(name))] = parse_metres(value, f"{where}: cable {name}")
    elif isinstance(data, list):
        if len(data) != structure.n_cables:
            raise TensegrityError(
                f"{where}: expected {structure.n_cables} lengths (one per cable), got {len(data)}"
            )
        lengths = np.array([parse_metres(v, f"{where}[{i}]") for i, v in enumerate(data)])
    else:
        raise TensegrityError(f"{where}: expected a list of lengths or a mapping 'I-J': metres")
    return lengths


def pairs(array: Iterable) -> list[list[int]]:
    """[[i, j], ...] as plain ints."""
    return [[int(a), int(b)] for a, b in array]


def print_json(value: Any) -> None:
    """Print `value` as JSON on standard output."""
    json.dump(jsonable(value), sys.stdout, indent=1)
    sys.stdout.write("\n")
