"""The simulated HAL: `Actuators` and `Imu` implemented directly on a simulated world (a `Plant`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from tensegrity_roll.hal.interfaces import Actuators, ActuatorState, Imu, ImuSample
from tensegrity_roll.hal.world.plant import Plant

AMPS_PER_NEWTON = 0.05  # A/N: spool radius over torque constant, for the current reading


class SimActuators(Actuators):
    """Actuators of a simulated robot; feedback is always fresh (age 0)."""

    def __init__(self, robot: Plant, max_speed: float = 0.05, stale_after: float = 0.06,
                 clock: Callable[[], float] | None = None) -> None:  # fmt: skip
        structure = robot.structure
        super().__init__(structure.d_min, structure.d_max, max_speed, stale_after, clock or (lambda: robot.time))
        self.robot = robot
        self._previous = robot.lengths.copy()
        self._previous_time = robot.time

    def _open(self) -> None:
        pass

    def _close(self) -> None:
        self.robot.hold()

    def _initial_lengths(self) -> np.ndarray:
        return self.robot.lengths.copy()

    def _enable(self) -> None:
        pass

    def _send_targets(self, targets: dict[int, float]) -> None:
        self.robot.set_targets(targets)

    def _send_hold(self) -> None:
        self.robot.hold()

    def _send_estop(self) -> None:
        self.robot.hold()

    def _send_clear(self, name: str) -> None:
        pass

    def _read_states(self) -> list[ActuatorState]:
        robot = self.robot
        elapsed = robot.time - self._previous_time
        velocity = (robot.lengths - self._previous) / elapsed if elapsed > 0 else np.zeros_like(robot.lengths)
        self._previous, self._previous_time = robot.lengths.copy(), robot.time
        tensions = robot.measured_tensions()
        return [ActuatorState(cable=c, length=float(robot.lengths[c]), velocity=float(velocity[c]),
                              current=float(tensions[c] * AMPS_PER_NEWTON), tension=float(tensions[c]),
                              temperature=35.0) for c in range(robot.structure.n_cables)]  # fmt: skip


class SimImu(Imu):
    """The simulated robot's IMU."""

    def __init__(self, robot: Plant) -> None:
        self.robot = robot

    def samples(self) -> list[ImuSample]:
        return [ImuSample(time=t, accel=a, gyro=g) for t, a, g in self.robot.take_imu()]
