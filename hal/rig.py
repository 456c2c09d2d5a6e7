"""A bench rig: a simulated robot, the HAL the onboard code talks to, and what lies between.

`make_rig(kind, robot)` with kind (`KINDS`, the bench's `--hal`)
  * "sim": the `sim` backend, straight on the robot model;
  * "can-virtual": the `can` backend on python-can's virtual bus, the boards emulated on it;
  * "serial-pty": the `serial` backends (actuators and IMU) on two ptys, the devices emulated on
    the master ends.
Each setup only places the emulated devices and writes the `hal:` / `imu:` configs; the HAL
itself comes from `hal.backends.registry`, as on the robot. `rig.advance(dt)` moves the
simulated world on: the devices handle what the host sent, the plant moves, the devices publish
feedback. Everything runs on the simulated clock.
"""

from __future__ import annotations

import os
import tty
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from tensegrity_roll.hal.backends.registry import actuators_from_config, imu_from_config

if TYPE_CHECKING:
    from tensegrity_roll.hal.interfaces import Actuators, Imu
    from tensegrity_roll.hal.world.quasi_static import SimulatedRobot


@dataclass
class Setup:
    """What a rig kind puts around the robot: HAL configs (registry mappings) and the devices."""

    hal: dict
    imu: dict
    devices: list = field(default_factory=list)
    fds: list[int] = field(default_factory=list)  # pty ends to close with the rig


def _sim(robot: SimulatedRobot) -> Setup:
    return Setup({"kind": "sim"}, {"kind": "sim"})


def _can_virtual(robot: SimulatedRobot) -> Setup:
    from tensegrity_roll.hal.emulators.devices import CanBoardsEmulator

    channel = f"tensegrity-{uuid.uuid4().hex[:8]}"
    return Setup({"kind": "can", "interface": "virtual", "channel": channel}, {"kind": "sim"},
                 [CanBoardsEmulator(robot, channel)])  # fmt: skip


def _serial_pty(robot: SimulatedRobot) -> Setup:
    from tensegrity_roll.hal.emulators.devices import SerialBoardEmulator, SerialImuEmulator

    board_master, board_slave, board_path = _pty()
    imu_master, imu_slave, imu_path = _pty()
    devices = [SerialBoardEmulator(robot, board_master), SerialImuEmulator(robot, imu_master)]
    return Setup({"kind": "serial", "port": board_path}, {"kind": "serial", "port": imu_path}, devices,
                 [board_master, board_slave, imu_master, imu_slave])  # fmt: skip


SETUPS: dict[str, Callable[[SimulatedRobot], Setup]] = {"sim": _sim, "can-virtual": _can_virtual,
                                                        "serial-pty": _serial_pty}  # fmt: skip
KINDS = tuple(SETUPS)


@dataclass
class Rig:
    kind: str
    robot: SimulatedRobot
    actuators: Actuators
    imu: Imu
    devices: list = field(default_factory=list)
    _fds: list[int] = field(default_factory=list)

    def advance(self, dt: float) -> None:
        for device in self.devices:
            if hasattr(device, "service"):
                device.service()
        self.robot.advance(dt)
        for device in self.devices:
            device.publish()

    @property
    def refused_commands(self) -> list:
        """Commands a device refused as outside its limits (empty in a correct run)."""
        return [r for d in self.devices if hasattr(d, "safety") for r in d.safety.refused]

    def close(self) -> None:
        self.actuators.shutdown()
        self.imu.close()
        for device in self.devices:
            if hasattr(device, "close"):
                device.close()
        for fd in self._fds:
            os.close(fd)
        self._fds.clear()


def _pty() -> tuple[int, int, str]:
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


def make_rig(kind: str, robot: SimulatedRobot) -> Rig:
    """Build and activate a rig of `kind` around `robot`; see the module docstring."""
    from tensegrity_roll.hal.interfaces import HalError

    if kind not in SETUPS:
        raise HalError(f"unknown HAL {kind!r}: choose one of {', '.join(KINDS)}")
    setup = SETUPS[kind](robot)

    def clock() -> float:
        return robot.time

    rig = Rig(kind, robot, actuators_from_config(setup.hal, robot.structure, clock, robot),
              imu_from_config(setup.imu, robot), setup.devices, setup.fds)  # fmt: skip
    try:
        rig.actuators.configure()
        rig.advance(0.02)  # first feedback before activation
        rig.actuators.activate()
    except BaseException:
        rig.close()
        raise
    return rig
