"""Robot files: find a shipped robot by name or read a YAML file, and give it back as text.

Beyond the model's own checks (`structure_from_dict`), a robot file's physical values must lie in
ranges a real robot of this kind could have, so that a typo ends in one line naming the field, not
in a relaxation that overflows (`ROBOT_RANGES`): `schema` 1; a non-empty `name`; node coordinates
within ±100 m; node masses in [0, 1000] kg; springs per cable 1..100; spring stiffness in
[1e-2, 1e7] N/m; rest and actuator lengths in [0, 100] m; rod diameter in [0, 10] m.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from tensegrity_roll.onboard.core.text_files import read_text
from tensegrity_roll.onboard.core.validate import number_in
from tensegrity_roll.onboard.core.yaml_text import load_yaml, yaml_problem
from tensegrity_roll.onboard.model.structure import Structure, StructureError, structure_from_dict

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"


def shipped_robots() -> list[str]:
    """Names of the robots shipped with the package."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml"))


def robot_path(name_or_path: str | Path) -> Path:
    """The file behind a shipped robot name or a path; StructureError when neither exists."""
    if not str(name_or_path).strip():
        raise StructureError(f"the robot name is empty: give one of {', '.join(shipped_robots())} or a YAML file")
    candidate = Path(name_or_path)
    if candidate.is_file():
        return candidate
    shipped = ROBOTS_DIR / f"{name_or_path}.yaml"
    if candidate.suffix not in (".yaml", ".yml") and shipped.is_file():
        return shipped
    if candidate.is_dir():
        raise StructureError(f"robot file {str(candidate)!r} is a directory, not a file")
    if candidate.suffix in (".yaml", ".yml"):
        raise StructureError(f"robot file {str(candidate)!r} does not exist")
    raise StructureError(
        f"unknown robot {str(name_or_path)!r}: not a file, and not one of {', '.join(shipped_robots())}"
    )


def robot_text(name_or_path: str | Path) -> str:
    """The YAML text of a robot file (a shipped one to copy, or a user's)."""
    return read_text(robot_path(name_or_path), "robot file", StructureError)


_CACHE: dict[tuple[str, float], Structure] = {}


def load_robot(name_or_path: str | Path) -> Structure:
    """Load and validate a robot by shipped name or YAML path (cached by path and mtime)."""
    path = robot_path(name_or_path)
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _CACHE:
        try:
            data = load_yaml(read_text(path, "robot file", StructureError))
        except yaml.YAMLError as error:
            first = yaml_problem(error)
            raise StructureError(f"robot file {str(path)!r} is not valid YAML: {first}") from None
        _CACHE[key] = robot_from_dict(data)
    return _CACHE[key]


SCHEMAS = (1,)  # robot-file schema versions this package reads
ROBOT_RANGES = {  # (low, high, unit) of each physical value in a robot file
    "position": (-100.0, 100.0, " m"),
    "mass": (0.0, 1000.0, " kg"),
    "springs": (1.0, 100.0, ""),
    "stiffness": (1e-2, 1e7, " N/m"),
    "rest_length": (0.0, 100.0, " m"),
    "d_min": (0.0, 100.0, " m"),
    "d_max": (0.0, 100.0, " m"),
    "d_neutral": (0.0, 100.0, " m"),
    "rod_diameter": (0.0, 10.0, " m"),
}


def robot_from_dict(data: Any) -> Structure:
    """The Structure of a parsed robot file: `check_ranges`, then the model's own checks."""
    check_ranges(data)
    return structure_from_dict(data)


def check_ranges(data: Any) -> None:
    """StructureError naming the first field of a parsed robot file outside `ROBOT_RANGES` (or a
    schema other than `SCHEMAS`, an empty name); what it cannot read is left to `structure_from_dict`."""
    if not isinstance(data, Mapping):
        return
    if "schema" in data and (isinstance(data["schema"], bool) or data["schema"] not in SCHEMAS):
        raise StructureError(f"robot file: schema {data['schema']!r} is not one this package reads "
                             f"({', '.join(map(str, SCHEMAS))})")  # fmt: skip
    if "name" in data and not str(data["name"]).strip():
        raise StructureError("robot file: name must not be empty")
    nodes = data.get("nodes")
    for i, node in enumerate(nodes if isinstance(nodes, Sequence) and not isinstance(nodes, str) else []):
        if not isinstance(node, Mapping):
            continue
        position = node.get("position")
        if isinstance(position, Sequence) and not isinstance(position, str):
            for axis, value in enumerate(position):
                _in_range(value, "position", f"nodes[{i}].position[{axis}]")
        if "mass" in node:
            _in_range(node["mass"], "mass", f"nodes[{i}].mass")
    if "rod_diameter" in data:
        _in_range(data["rod_diameter"], "rod_diameter", "rod_diameter")
    defaults = data.get("cable_defaults")
    cables = data.get("cables")
    entries = [("cable_defaults", defaults)] + [
        (f"cables[{c}]", cable) for c, cable in enumerate(cables if isinstance(cables, Sequence) else [])
    ]
    for where, entry in entries:
        if isinstance(entry, Mapping):
            for key in ("springs", "stiffness", "rest_length", "d_min", "d_max", "d_neutral"):
                if key in entry:
                    _in_range(entry[key], key, f"{where}.{key}")


def _in_range(value: Any, key: str, where: str) -> None:
    """StructureError when `value` is no number (YAML reads `1e300` as text, which Python's float
    would take) or lies outside `ROBOT_RANGES[key]`."""
    low, high, unit = ROBOT_RANGES[key]
    number_in(value, where, low, high, unit, StructureError)
