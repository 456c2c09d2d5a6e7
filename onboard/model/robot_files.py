"""Robot files: find a shipped robot by name or read a YAML file, and give it back as text."""

from __future__ import annotations

from pathlib import Path

import yaml
from tensegrity_roll.onboard.core.text_files import read_text
from tensegrity_roll.onboard.core.yaml_text import load_yaml, yaml_problem
from tensegrity_roll.onboard.model.structure import Structure, StructureError, structure_from_dict

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"


def shipped_robots() -> list[str]:
    """Names of the robots shipped with the package."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml"))


def robot_path(name_or_path: str | Path) -> Path:
    """The file behind a shipped robot name or a path; StructureError when neither exists."""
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
        _CACHE[key] = structure_from_dict(data)
    return _CACHE[key]
