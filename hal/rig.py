"""A bench rig: a simulated robot, the HAL the onboard code talks to, and what lies between.

`make_rig(kind, robot)` with kind
  * "sim": the simulated HAL straight on the robot model;
  * "can-virtual": `CanActuators` on python-can's virtual bus, the boards emulated on it;
  * "serial-pty": `SerialActuators` and `SerialImu` on two ptys, the devices emulated on the
    master ends.
`rig.advance(dt)` moves the simulated world on: the devices handle what the host sent, the
plant moves, the devices publish feedback. Everything runs on the simulated clock.
"""

from __future__ import annotations

import os
import tty
import uuid
from dataclasses import dataclass, field

from tensegrity_roll.hal.backends.can_backend import CanActuators
from tensegrity_roll.hal.backends.serial_backend import SerialActuators, SerialImu
from tensegrity_roll.hal.backends.sim_hal import SimActuators, SimImu
from tensegrity_roll.hal.emulators.devices import CanBoardsEmulator, SerialBoardEmulator, SerialImuEmulator
from tensegrity_roll.hal.interfaces import Actuators, HalError, Imu
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot

KINDS = ("sim", "can-virtual", "serial-pty")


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
    structure = robot.structure

    def clock() -> float:
        return robot.time

    if kind == "sim":
        rig = Rig(kind, robot, SimActuators(robot), SimImu(robot))
    elif kind == "can-virtual":
        channel = f"tensegrity-{uuid.uuid4().hex[:8]}"
        emulator = CanBoardsEmulator(robot, channel)
        actuators = CanActuators(structure.d_min, structure.d_max, channel=channel, clock=clock)
        rig = Rig(kind, robot, actuators, SimImu(robot), [emulator])
    elif kind == "serial-pty":
        board_master, board_slave, board_path = _pty()
        imu_master, imu_slave, imu_path = _pty()
        devices = [SerialBoardEmulator(robot, board_master), SerialImuEmulator(robot, imu_master)]
        actuators = SerialActuators(structure.d_min, structure.d_max, url=board_path, clock=clock)
        fds = [board_master, board_slave, imu_master, imu_slave]
        rig = Rig(kind, robot, actuators, SerialImu(imu_path), devices, fds)
    else:
        raise HalError(f"unknown HAL {kind!r}: choose one of {', '.join(KINDS)}")
    try:
        rig.actuators.configure()
        rig.actuators.activate(wait=rig.advance)  # the world moves on while the host waits for the boards
    except BaseException:
        rig.close()
        raise
    return rig
