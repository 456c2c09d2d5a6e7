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

A pty delivers bytes asynchronously (a kernel worker moves them to the other end), so on a loaded
machine a frame written in one simulated cycle could arrive cycles later and trip the stale-feedback
or watchdog checks on time that never passed. The serial rig therefore waits, each cycle, until
every byte written to either end of each pty is readable at the other (an event polled with a
generous wall-clock deadline, never a fixed sleep).
"""

from __future__ import annotations

import fcntl
import os
import struct
import termios
import time
import tty
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from tensegrity_roll.hal import RIG_KINDS
from tensegrity_roll.hal.backends.registry import actuators_from_config, imu_from_config

if TYPE_CHECKING:
    from tensegrity_roll.hal.interfaces import Actuators, Imu
    from tensegrity_roll.hal.world.plant import Plant


@dataclass
class Setup:
    """What a rig kind puts around the robot: HAL configs (registry mappings) and the devices."""

    hal: dict
    imu: dict
    devices: list = field(default_factory=list)
    fds: list[int] = field(default_factory=list)  # pty ends to close with the rig
    ptys: list[tuple] = field(default_factory=list)  # (device, "actuators" | "imu", master fd, slave fd)


def _sim(robot: Plant) -> Setup:
    return Setup({"kind": "sim"}, {"kind": "sim"})


def _can_virtual(robot: Plant) -> Setup:
    from tensegrity_roll.hal.emulators.devices import CanBoardsEmulator

    channel = f"tensegrity-{uuid.uuid4().hex[:8]}"
    return Setup({"kind": "can", "interface": "virtual", "channel": channel}, {"kind": "sim"},
                 [CanBoardsEmulator(robot, channel)])  # fmt: skip


def _serial_pty(robot: Plant) -> Setup:
    from tensegrity_roll.hal.emulators.devices import SerialBoardEmulator, SerialImuEmulator

    board_master, board_slave, board_path = _pty()
    imu_master, imu_slave, imu_path = _pty()
    board, imu = SerialBoardEmulator(robot, board_master), SerialImuEmulator(robot, imu_master)
    return Setup({"kind": "serial", "port": board_path}, {"kind": "serial", "port": imu_path}, [board, imu],
                 [board_master, board_slave, imu_master, imu_slave],
                 [(board, "actuators", board_master, board_slave), (imu, "imu", imu_master, imu_slave)])  # fmt: skip


KINDS = RIG_KINDS
SETUPS: dict[str, Callable[[Plant], Setup]] = dict(zip(KINDS, (_sim, _can_virtual, _serial_pty), strict=True))


@dataclass
class Rig:
    kind: str
    robot: Plant
    actuators: Actuators
    imu: Imu
    devices: list = field(default_factory=list)
    _fds: list[int] = field(default_factory=list)
    _ptys: list[tuple] = field(default_factory=list)  # (device, host link, master fd, slave fd)

    def advance(self, dt: float) -> None:
        self._settle(host_to_device=True)
        for device in self.devices:
            if hasattr(device, "service"):
                device.service()
        self.robot.advance(dt)
        for device in self.devices:
            device.publish()
        self._settle(host_to_device=False)

    def _settle(self, host_to_device: bool) -> None:
        """Wait until every byte written to one end of each pty is readable at the other."""
        deadline = time.monotonic() + SETTLE_DEADLINE
        for device, link, master, slave in self._ptys:
            sender, receiver, fd = (link, device, master) if host_to_device else (device, link, slave)
            while (pending := sender.bytes_out - receiver.bytes_in) > 0 and time.monotonic() < deadline:
                queued = _readable(fd)
                if queued >= min(pending, TTY_QUEUE):  # all there (or the queue is full, as a UART's)
                    break
                time.sleep(0.0005)

    @property
    def refused_commands(self) -> list:
        """Commands a device refused as outside its limits (empty in a correct run)."""
        return [r for d in self.devices if hasattr(d, "refused") for r in d.refused]

    def close(self) -> None:
        self.actuators.shutdown()
        self.imu.close()
        for device in self.devices:
            if hasattr(device, "close"):
                device.close()
        for fd in self._fds:
            os.close(fd)
        self._fds.clear()


SETTLE_DEADLINE = 5.0  # s of wall clock a cycle waits at most for a pty to deliver
TTY_QUEUE = 4095  # bytes a tty input queue holds; beyond this the kernel drops


def _readable(fd: int) -> int:
    """Bytes waiting to be read on a tty fd (FIONREAD)."""
    return struct.unpack("i", fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0"))[0]


def _pty() -> tuple[int, int, str]:
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


def make_rig(kind: str, robot: Plant) -> Rig:
    """Build and activate a rig of `kind` around `robot`; see the module docstring."""
    from tensegrity_roll.hal.interfaces import HalError

    if kind not in SETUPS:
        raise HalError(f"unknown HAL {kind!r}: choose one of {', '.join(KINDS)}")
    setup = SETUPS[kind](robot)

    def clock() -> float:
        return robot.time

    actuators = actuators_from_config(setup.hal, robot.structure, clock, robot)
    imu = imu_from_config(setup.imu, robot)
    links = {"actuators": getattr(actuators, "link", None), "imu": getattr(imu, "link", None)}
    ptys = [(device, links[side], master, slave) for device, side, master, slave in setup.ptys]
    rig = Rig(kind, robot, actuators, imu, setup.devices, setup.fds, ptys)
    try:
        rig.actuators.configure()
        rig.actuators.activate(wait=rig.advance)  # the world moves on while the host waits for the boards
    except BaseException:
        rig.close()
        raise
    return rig
