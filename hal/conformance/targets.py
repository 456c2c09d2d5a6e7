"""What the conformance suite talks to: a bus or port given by the user (wall clock), or the
package's own emulated boards in this process (simulated clock, deterministic).

`open_target(bus, robot, ...)` returns a `Target` (wire, pacer, close). `bus` is "can" or
"serial"; with `emulated=True` a fresh emulator of `robot` is built (CAN on python-can's virtual
bus, serial on a pty) and stepped one control period per `Pacer.step()` through `hal.rig.Rig`.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass, field

import can
from tensegrity_roll.hal.backends.serial_backend import open_port
from tensegrity_roll.hal.conformance.suite import PERIOD, Pacer, WallPacer
from tensegrity_roll.hal.conformance.wire import BoardWire, CanBoardWire, SerialBoardWire
from tensegrity_roll.hal.emulators.devices import CanBoardsEmulator, SerialBoardEmulator
from tensegrity_roll.hal.interfaces import HalError
from tensegrity_roll.hal.rig import Rig, _pty
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
from tensegrity_roll.onboard.model.structure import Structure


class EmulatedPacer(Pacer):
    """One control period of the emulated world per step, on its simulated clock."""

    def __init__(self, rig: Rig, wire: BoardWire) -> None:
        self.rig, self.wire = rig, wire

    def clock(self) -> float:
        return self.rig.robot.time

    def step(self) -> None:
        self.rig.advance(PERIOD)
        self.wire.poll()


@dataclass
class Target:
    wire: BoardWire
    pacer: Pacer
    description: str
    closers: list[Callable[[], None]] = field(default_factory=list)

    def close(self) -> None:
        for closer in reversed(self.closers):
            closer()
        self.closers.clear()


def open_target(bus: str, structure: Structure, *, node: int = 1, options: dict | None = None,
                emulated: bool = False, emulator_version: int | None = None) -> Target:  # fmt: skip
    """A board to check: CAN `node` or the serial board, on the bus `options` describe (the backend
    registry's: interface, channel, bitrate, options; port, baudrate), or an emulated one."""
    if bus == "can":
        return _can_target(structure, node, options or {}, emulated, emulator_version)
    if bus == "serial":
        return _serial_target(structure, options or {}, emulated, emulator_version)
    raise HalError(f"unknown bus {bus!r}: choose can or serial")


def _can_target(structure: Structure, node: int, options: dict, emulated: bool,
                emulator_version: int | None) -> Target:  # fmt: skip
    if emulated:
        robot = SimulatedRobot(structure)
        channel = f"conformance-{uuid.uuid4().hex[:8]}"
        kwargs = {} if emulator_version is None else {"version": emulator_version}
        emulator = CanBoardsEmulator(robot, channel, **kwargs)
        bus = can.Bus(interface="virtual", channel=channel)
        wire = CanBoardWire(bus, node, lambda: robot.time)
        rig = Rig("conformance", robot, None, None, [emulator])  # type: ignore[arg-type]
        return Target(wire, EmulatedPacer(rig, wire), f"emulated CAN board {node} ({structure.name})",
                      [emulator.close, bus.shutdown])  # fmt: skip
    interface, channel = options.get("interface", "socketcan"), options.get("channel", "can0")
    try:
        bus = can.Bus(interface=interface, channel=channel, bitrate=options.get("bitrate", 1_000_000),
                      **options.get("options", {}))  # fmt: skip
    except (can.CanError, OSError, ValueError, ImportError, RuntimeError) as error:
        raise HalError(f"cannot open CAN {interface}:{channel}: {error}") from None
    wire = CanBoardWire(bus, node, _monotonic)
    return Target(wire, WallPacer(wire), f"CAN board {node} on {interface}:{channel}", [bus.shutdown])


def _serial_target(structure: Structure, options: dict, emulated: bool, emulator_version: int | None) -> Target:
    n = structure.n_cables
    if emulated:
        robot = SimulatedRobot(structure)
        master, slave, path = _pty()
        kwargs = {} if emulator_version is None else {"version": emulator_version}
        board = SerialBoardEmulator(robot, master, **kwargs)
        wire = SerialBoardWire(open_port(path), n, lambda: robot.time)
        rig = Rig("conformance", robot, None, None, [board], [master, slave], [(board, wire, master, slave)])  # type: ignore[arg-type]
        return Target(wire, EmulatedPacer(rig, wire), f"emulated serial board ({structure.name}, {n} spools)",
                      [lambda: _close_fds(rig), wire.close])  # fmt: skip
    port = options.get("port")
    if port is None:
        raise HalError("a serial target needs --port")
    wire = SerialBoardWire(open_port(port, options.get("baudrate", 921_600)), n, _monotonic)
    return Target(wire, WallPacer(wire), f"serial board on {port} ({n} spools)", [wire.close])


def _close_fds(rig: Rig) -> None:
    import os

    for fd in rig._fds:
        os.close(fd)
    rig._fds.clear()


def _monotonic() -> float:
    import time

    return time.monotonic()
