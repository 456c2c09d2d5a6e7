"""Bench scenes (YAML): which robot, where it starts and goes, the ground, the IMU noise, faults.

    robot: six-rod               # shipped name or robot file
    start: [0, 4, 8]             # base polygon (node indices), optional
    goal: [3.0, 0.0]             # m, each within ±1000
    steps: 10
    ground: flat                 # or {incline_deg: 5, direction_deg: 0}
    world: quasi-static          # or dynamic (MuJoCo; needs the `dynamic` extra)
    imu_noise: {accel: 0.05, gyro: 0.005}
    faults:
      - {kind: cable_break, cable: "0-4", at_step: 3}
      - {kind: jam, cable: "1-6", at_step: 5}
      - {kind: imu_dropout, at_step: 2, duration: 0.5}

A fault's `at_step` k: injected with the robot at rest before step k (after k − 1 steps
attempted); `bench` prints the line `step  k: injected before this step: …`, and `step  n: fault
detected: …` when the robot notices it (a broken cable can go unnoticed for a step, until a
deformation needs it). `emulate`, which sees landings, not steps, injects it after k − 1 landings
(the same moment when every step lands once).

Only what a scene names is modelled: no incline unless `ground` asks, no fault model unless
`faults` lists one. Numbers are finite and bounded (the goal within ±1000 m,
`validate.COORDINATE_LIMIT`; noise and dropouts below the `MAX_*` figures); TensegrityError
names the field otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tensegrity_roll.hal.world import WORLDS
from tensegrity_roll.onboard.app.cli_args import parse_pair, read_data_file, robot_and_start
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.validate import number_in, only_known_fields, point
from tensegrity_roll.onboard.model.structure import Structure

DEFAULT_SCENE = Path(__file__).resolve().parent / "scenes" / "default.yaml"
MAX_ACCEL_NOISE = 10.0  # m/s² (1 sigma): about g, beyond any IMU's noise
MAX_GYRO_NOISE = 1.0  # rad/s (1 sigma)
MAX_DROPOUT = 60.0  # s of IMU silence in one imu_dropout
FAULT_KINDS = ("cable_break", "jam", "imu_dropout")
SCENE_FIELDS = frozenset({"robot", "start", "goal", "steps", "ground", "imu_noise", "faults", "description",
                          "world"})
FAULT_FIELDS = {  # what each fault kind may say
    "cable_break": frozenset({"kind", "at_step", "cable"}),
    "jam": frozenset({"kind", "at_step", "cable"}),
    "imu_dropout": frozenset({"kind", "at_step", "duration"}),
}


@dataclass(frozen=True)
class Fault:
    kind: str
    at_step: int
    cable: int | None = None
    duration: float = 0.5  # s, for imu_dropout


@dataclass(frozen=True)
class Scene:
    structure: Structure
    start: int | None
    goal: tuple[float, float]
    steps: int
    incline: float = 0.0  # rad
    incline_direction: float = 0.0  # rad
    accel_noise: float = 0.05
    gyro_noise: float = 0.005
    faults: tuple[Fault, ...] = field(default_factory=tuple)
    source: str = ""
    world: str = "quasi-static"


def _number(value: Any, where: str, low: float = -math.inf, high: float = math.inf, unit: str = "") -> float:
    return number_in(value, f"scene: {where}", low, high, unit)


def load_scene(path: str | Path | None = None, robot: str | None = None) -> Scene:
    """The scene in `path` (YAML), or the embedded default; `robot` (a shipped name or robot file)
    replaces the scene's robot. TensegrityError names a bad field."""
    file = Path(path) if path else DEFAULT_SCENE
    data = read_data_file(file)
    if not isinstance(data, dict):
        raise TensegrityError(f"scene {str(file)!r}: top level must be a mapping")
    only_known_fields(data, SCENE_FIELDS, "scene")
    if robot is not None:
        data = {**data, "robot": robot}
    structure, start = robot_and_start(data, "scene")
    goal = point(data.get("goal", [3.0, 0.0]), "scene: goal")
    steps = data.get("steps", 10)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise TensegrityError(f"scene: steps must be a whole number ≥ 1, got {steps!r}")
    incline = direction = 0.0
    ground = data.get("ground", "flat")
    if ground != "flat":
        if not isinstance(ground, dict) or "incline_deg" not in ground:
            raise TensegrityError("scene: ground must be 'flat' or {incline_deg: ANGLE, direction_deg: ANGLE}")
        only_known_fields(ground, frozenset({"incline_deg", "direction_deg"}), "scene: ground")
        incline = math.radians(_number(ground["incline_deg"], "ground.incline_deg"))
        direction = math.radians(_number(ground.get("direction_deg", 0.0), "ground.direction_deg", -360, 360, "°"))
        if not 0 <= incline < math.radians(45):
            raise TensegrityError("scene: ground.incline_deg must be in [0, 45)")
    world = data.get("world", "quasi-static")
    if world not in WORLDS:
        raise TensegrityError(f"scene: world must be one of {', '.join(WORLDS)}, got {world!r}")
    noise = data.get("imu_noise", {}) or {}
    if not isinstance(noise, dict):
        raise TensegrityError("scene: imu_noise must be {accel: m/s², gyro: rad/s}")
    only_known_fields(noise, frozenset({"accel", "gyro"}), "scene: imu_noise")
    faults = []
    for k, entry in enumerate(data.get("faults", []) or []):
        where = f"faults[{k}]"
        if not isinstance(entry, dict) or entry.get("kind") not in FAULT_KINDS:
            raise TensegrityError(f"scene: {where}.kind must be one of {', '.join(FAULT_KINDS)}")
        at_step = entry.get("at_step")
        if isinstance(at_step, bool) or not isinstance(at_step, int) or at_step < 1:
            raise TensegrityError(f"scene: {where}.at_step must be a step number ≥ 1")
        if at_step > steps:
            raise TensegrityError(f"scene: {where}.at_step {at_step} is beyond the scene's {steps} steps")
        only_known_fields(entry, FAULT_FIELDS[entry["kind"]], f"scene: {where} ({entry['kind']})")
        cable = None
        if entry["kind"] != "imu_dropout":
            if "cable" not in entry:
                raise TensegrityError(f"scene: {where} needs a cable 'I-J'")
            try:
                cable = structure.cable_index(*parse_pair(str(entry["cable"])))
            except TensegrityError as error:
                raise TensegrityError(f"scene: {where}.cable: {error}") from None
        duration = _number(entry.get("duration", 0.5), f"{where}.duration", 0, MAX_DROPOUT, " s")
        faults.append(Fault(entry["kind"], at_step, cable, duration))
    return Scene(structure=structure, start=start, goal=goal,
                 steps=steps, incline=incline, incline_direction=direction,
                 accel_noise=_number(noise.get("accel", 0.05), "imu_noise.accel", 0, MAX_ACCEL_NOISE, " m/s²"),
                 gyro_noise=_number(noise.get("gyro", 0.005), "imu_noise.gyro", 0, MAX_GYRO_NOISE, " rad/s"),
                 faults=tuple(faults),
                 source=str(file), world=world)  # fmt: skip
