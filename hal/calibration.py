"""Per-cable calibration the HAL applies at the wire: a length offset and a tension-sensor zero.

    true length (m)  = wire length + length_offset_m[cable]
    current (A)      = wire current − current_zero_a[cable]    (tension = max(0, current × N/A))

The file (YAML, written by `tensegrity hw calibrate`, named by a run config's `calibration:`)::

    robot: six-rod
    cables:
      0: {length_offset_m: 0.0012, current_zero_a: 0.031}
      5: {length_offset_m: -0.0004}

Cables not listed get 0 for both. Offsets are limited to ±`MAX_OFFSET` m and zeros to
±`MAX_ZERO` A: anything larger is a measurement mistake, not a calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from tensegrity_roll.onboard.core.atomic import write_text_atomic
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.yaml_text import load_yaml, yaml_problem

MAX_OFFSET = 0.05  # m
MAX_ZERO = 2.0  # A
FIELDS = {"length_offset_m": MAX_OFFSET, "current_zero_a": MAX_ZERO}


class CalibrationError(TensegrityError):
    """A calibration file that does not fit the robot."""


@dataclass
class Calibration:
    """Offsets for every cable: `length_offset` (C,) m and `current_zero` (C,) A."""

    length_offset: np.ndarray
    current_zero: np.ndarray

    @classmethod
    def identity(cls, n_cables: int) -> Calibration:
        return cls(np.zeros(n_cables), np.zeros(n_cables))

    def to_wire(self, cable: int, length: float) -> float:
        """m on the wire for a true length (m)."""
        return length - float(self.length_offset[cable])

    def from_wire(self, cable: int, wire_length: float) -> float:
        """True length (m) of a length read on the wire."""
        return wire_length + float(self.length_offset[cable])

    def current(self, cable: int, wire_current: float) -> float:
        """A: the wire's current reading less the sensor's zero."""
        return wire_current - float(self.current_zero[cable])

    def to_dict(self, robot: str) -> dict:
        cables = {}
        for cable in range(self.length_offset.size):
            pairs = (("length_offset_m", self.length_offset), ("current_zero_a", self.current_zero))
            entry = {name: float(values[cable]) for name, values in pairs if values[cable]}
            if entry:
                cables[cable] = entry
        return {"robot": robot, "cables": cables}


def load_calibration(path: str | Path, robot: str, n_cables: int) -> Calibration:
    """Read a calibration file for `robot` (n_cables cables); CalibrationError names what is wrong."""
    try:
        data = load_yaml(Path(path).read_text(encoding="utf-8")) or {}
    except OSError as error:
        raise CalibrationError(f"calibration {path}: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise CalibrationError(f"calibration {path}: {yaml_problem(error)}") from None
    return parse_calibration(data, robot, n_cables, str(path))


def parse_calibration(data: object, robot: str, n_cables: int, source: str = "calibration") -> Calibration:
    if not isinstance(data, dict) or not isinstance(data.get("cables", {}), dict):
        raise CalibrationError(f"{source}: expected a mapping with 'robot' and 'cables'")
    if data.get("robot", robot) != robot:
        raise CalibrationError(f"{source}: made for robot {data.get('robot')!r}, not {robot!r}")
    calibration = Calibration.identity(n_cables)
    targets = {"length_offset_m": calibration.length_offset, "current_zero_a": calibration.current_zero}
    for cable, entry in (data.get("cables") or {}).items():
        if not isinstance(cable, int) or not 0 <= cable < n_cables:
            raise CalibrationError(f"{source}: cable {cable!r} is not one of 0..{n_cables - 1}")
        if not isinstance(entry, dict) or set(entry) - set(FIELDS):
            raise CalibrationError(f"{source}: cable {cable} takes only {', '.join(FIELDS)}")
        for name, value in entry.items():
            if not isinstance(value, (int, float)) or not math.isfinite(value) or abs(value) > FIELDS[name]:
                raise CalibrationError(f"{source}: cable {cable} {name} = {value!r} is not within ±{FIELDS[name]}")
            targets[name][cable] = float(value)
    return calibration


def save_calibration(path: str | Path, calibration: Calibration, robot: str) -> None:
    """Write the file atomically."""
    write_text_atomic(Path(path), yaml.safe_dump(calibration.to_dict(robot), sort_keys=False))
