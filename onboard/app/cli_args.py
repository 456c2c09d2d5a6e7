"""Parsing and printing helpers shared by the subcommands (cable names, lengths files, JSON)."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from tensegrity_roll.onboard.core.atomic import writable_folder
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.jsonable import jsonable
from tensegrity_roll.onboard.core.text_files import read_text
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics.stability import face_index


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


def cable_name(structure: Structure, cable: int) -> str:
    """'I-J': the cable's name by its two node indices."""
    i, j = structure.cables[cable]
    return f"{int(i)}-{int(j)}"


def cable_names(structure: Structure, cables: Iterable[int]) -> list[str]:
    """['I-J', ...] for cable indices (the form every JSON output and message uses)."""
    return [cable_name(structure, int(c)) for c in cables]


def check_failures(structure: Structure, broken: list[int], jammed: dict[int, float],
                   lengths: Mapping[int, float] | None = None) -> None:  # fmt: skip
    """TensegrityError when one cable is both broken and jammed, or (`lengths`: --set, cable index →
    m) both set and broken or jammed (`broken`: cable indices; `jammed`: cable index → length, m)."""
    lengths = lengths or {}
    clashes = ((broken, jammed, "--broken and --jammed: a broken cable carries nothing to jam"),
               (broken, lengths, "--broken and --set: a broken cable has no length to set"),
               (jammed, lengths, "--jammed and --set: a jammed actuator stays at its stuck length"))  # fmt: skip
    for first, second, why in clashes:
        both = sorted(set(first) & set(second))
        if both:
            raise TensegrityError(f"cable {', '.join(cable_names(structure, both))} is both {why}")


def broken_cables(structure: Structure, texts: Iterable[str]) -> list[int]:
    """Cable indices of repeated --broken I-J; TensegrityError when a cable is given twice."""
    found: dict[int, str] = {}
    for text in texts:
        cable = cable_of(structure, text)
        if cable in found:
            raise TensegrityError(f"--broken names cable {cable_name(structure, cable)} twice "
                                  f"({found[cable]!r} and {text!r})")  # fmt: skip
        found[cable] = text
    return list(found)


def assignments(structure: Structure, texts: Iterable[str], option: str,
                allow_out_of_limits: bool | None = None) -> dict[int, float]:  # fmt: skip
    """{cable index: length m} of repeated `option` I-J=METRES (`parse_assignment`); TensegrityError
    when a cable is given twice (the last would silently win)."""
    found: dict[int, tuple[float, str]] = {}
    for text in texts:
        cable, value = parse_assignment(structure, text, allow_out_of_limits)
        if cable in found:
            raise TensegrityError(f"{option} gives cable {cable_name(structure, cable)} twice "
                                  f"({found[cable][1]!r} and {text!r}): give it once")  # fmt: skip
        found[cable] = value, text
    return {cable: value for cable, (value, _) in found.items()}


def parse_base(structure: Structure, text: str) -> int:
    """The face index of --base I,J,K[,L]; TensegrityError when it is not a list of nodes or not a face."""
    try:
        nodes = [int(v) for v in text.split(",")]
    except ValueError:
        raise TensegrityError(f"--base {text!r} is not a list of node indices I,J,K[,L]") from None
    return face_index(structure, nodes)


def within_limits(structure: Structure, cable: int, value: float, where: str, allow: bool | None = None) -> float:
    """`value` (m), or TensegrityError when it lies outside the cable's [d_min, d_max] and `allow`
    (`--allow-out-of-limits`, for studies) is not given; None: the command has no such flag (the
    message does not offer it)."""
    low, high = float(structure.d_min[cable]), float(structure.d_max[cable])
    if not allow and not low - 1e-12 <= value <= high + 1e-12:
        hint = "" if allow is None else " (--allow-out-of-limits accepts it for a study)"
        raise TensegrityError(f"{where}: {value} m is outside cable {cable_name(structure, cable)}'s limits "
                              f"[{low}, {high}] m{hint}")  # fmt: skip
    return value


def parse_assignment(structure: Structure, text: str, allow_out_of_limits: bool | None = None) -> tuple[int, float]:
    """'I-J=METRES' as (cable index, length m), inside the cable's limits unless allowed (None: the
    command has no --allow-out-of-limits)."""
    if "=" not in text:
        raise TensegrityError(f"{text!r} is not of the form I-J=METRES")
    name, value = text.split("=", 1)
    cable = cable_of(structure, name)
    where = f"length of cable {name}"
    return cable, within_limits(structure, cable, parse_metres(value, where), where, allow_out_of_limits)


def parse_metres(text: Any, what: str) -> float:
    """A finite, non-negative number of metres (not a boolean: YAML's `true` is no length)."""
    if isinstance(text, bool):
        raise TensegrityError(f"{what}: {text!r} is not a number")
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise TensegrityError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise TensegrityError(f"{what}: {text!r} must be a finite, non-negative length in metres")
    return value


def output_folder(path: str | Path, option: str) -> Path:
    """The folder `path` for an output option, made if missing and checked writable before the
    work starts; TensegrityError ('OPTION: cannot write PATH: reason') when it is not."""
    return writable_folder(path, option)


def read_data_file(path: str | Path) -> Any:
    """Parse a YAML or JSON file (JSON is YAML); TensegrityError when missing or malformed."""
    import yaml
    from tensegrity_roll.onboard.core.yaml_text import load_yaml, yaml_problem

    file = Path(path)
    text = read_text(file)
    try:
        return load_yaml(text)
    except yaml.YAMLError as error:
        first = yaml_problem(error)
        raise TensegrityError(f"file {str(file)!r} is not valid YAML or JSON: {first}") from None


def lengths_from_data(structure: Structure, data: Any, where: str,
                      allow_out_of_limits: bool | None = None) -> np.ndarray:  # fmt: skip
    """(C,) m from a list in cable order or a mapping {'I-J': metres} over the neutral; each
    inside its cable's limits unless `allow_out_of_limits`."""
    lengths = structure.d_neutral.astype(float).copy()
    if isinstance(data, Mapping):
        names: dict[int, str] = {}
        for name, value in data.items():
            cable, label = cable_of(structure, str(name)), f"{where}: cable {name}"
            if cable in names:
                raise TensegrityError(f"{where}: {names[cable]!r} and {str(name)!r} are the same cable: give it once")
            names[cable] = str(name)
            lengths[cable] = within_limits(structure, cable, parse_metres(value, label), label, allow_out_of_limits)
    elif isinstance(data, list):
        if len(data) != structure.n_cables:
            raise TensegrityError(
                f"{where}: expected {structure.n_cables} lengths (one per cable), got {len(data)}"
            )
        labels = [f"{where}[{i}]" for i in range(len(data))]
        lengths = np.array([within_limits(structure, i, parse_metres(v, labels[i]), labels[i], allow_out_of_limits)
                            for i, v in enumerate(data)])  # fmt: skip
    else:
        raise TensegrityError(f"{where}: expected a list of lengths or a mapping 'I-J': metres")
    return lengths


def plural(count: int, noun: str, nouns: str | None = None) -> str:
    """'1 evaluation', '2 evaluations'; `nouns` when the plural is not noun + 's' ('policies')."""
    return f"{count} {noun if count == 1 else nouns or noun + 's'}"


def pairs(array: Iterable) -> list[list[int]]:
    """[[i, j], ...] as plain ints."""
    return [[int(a), int(b)] for a, b in array]


def print_json(value: Any) -> None:
    """Print `value` as JSON on standard output."""
    json.dump(jsonable(value), sys.stdout, indent=1)
    sys.stdout.write("\n")


def robot_and_start(data: Mapping[str, Any], where: str) -> tuple[Structure, int | None]:
    """The robot a scene or run config names (default six-rod) and the index of the base polygon its
    optional `start` lists (node indices); None when absent. TensegrityError names `where`."""
    structure = load_robot(str(data.get("robot", "six-rod")))
    if data.get("start") is None:
        return structure, None
    if not isinstance(data["start"], list):
        raise TensegrityError(f"{where}: start must be a list of node indices (a base polygon)")
    return structure, face_index(structure, data["start"])
