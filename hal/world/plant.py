"""The plant: what the simulated HAL, the device emulators and the bench need of a simulated world.

Two worlds implement it: `quasi_static.SimulatedRobot` (relaxation and rigid tipping, the
planner's own model) and `dynamic.DynamicRobot` (MuJoCo rigid bodies and tendons). Everything
above the world — `backends.sim_hal`, `emulators.devices`, `rig`, the bench — is typed against
`Plant`, so it runs over either. SI units throughout; the clock is simulated.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure

ImuReading = tuple[float, np.ndarray, np.ndarray]  # (time s, accel m/s² (3,), gyro rad/s (3,)), body frame


@runtime_checkable
class Plant(Protocol):
    """A simulated robot on the ground, advanced on a simulated clock."""

    structure: Structure
    time: float  # s, simulated
    lengths: np.ndarray  # (C,) m, actual actuator lengths
    targets: np.ndarray  # (C,) m, commanded actuator lengths
    base: int  # face index the robot rests on (the last one it settled on)
    landings: int  # settled landings on a new face so far
    # one entry per landing: {"time": s, "base": face, "gcom": [x, y] m, "rested": s, when the robot
    # came to rest on that face (the quasi-static world: the landing instant)}
    history: list[dict]

    def advance(self, dt: float) -> None:
        """Move the world on by `dt` s."""

    def set_targets(self, targets: dict[int, float]) -> None:
        """New actuator targets (m) for some cables; the actuators move toward them at their speed."""

    def hold(self) -> None:
        """Every actuator holds where it is."""

    def take_imu(self) -> list[ImuReading]:
        """IMU samples since the last call (specific force and angular rate in the body frame)."""

    def measured_tensions(self) -> np.ndarray:
        """(C,) N: cable tensions as a motor-current sensor reads them (noisy, ≥ 0)."""

    def world_positions(self) -> np.ndarray:
        """(N, 3) m: node positions in the world frame (z up)."""

    def gcom_world(self) -> np.ndarray:
        """(3,) m: the centre of mass projected along gravity onto the ground."""

    def break_cable(self, cable: int) -> None:
        """Fault: the cable breaks (carries no force from now on)."""

    def jam(self, cable: int) -> None:
        """Fault: the actuator stops where it is."""

    def imu_dropout(self, duration: float) -> None:
        """Fault: no IMU samples for `duration` s."""

    def imu_noise_burst(self, duration: float) -> None:
        """Fault: ten times the IMU noise for `duration` s."""

    @property
    def at_rest(self) -> bool:
        """True when the robot is not moving (beyond actuator motion)."""


def ground_normal(incline: float, direction: float) -> np.ndarray:
    """(3,) world up-normal of a ground plane inclined by `incline` rad, steepest ascent toward
    `direction` rad in the ground plane (z up when flat)."""
    if incline == 0:
        return np.array([0.0, 0.0, 1.0])
    tilt = np.array([np.cos(direction), np.sin(direction), 0.0])
    return -np.sin(incline) * tilt + np.cos(incline) * np.array([0.0, 0.0, 1.0])


def project_to_ground(point: np.ndarray, normal: np.ndarray, on_ground: np.ndarray) -> np.ndarray:
    """(3,) m: `point` moved along gravity (world z) onto the plane with up-normal `normal` through
    `on_ground` (3,)."""
    return point - ((point - on_ground) @ normal / normal[2]) * np.array([0.0, 0.0, 1.0])
