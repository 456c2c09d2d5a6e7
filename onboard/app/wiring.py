"""The HAL a run config names: actuators on a serial port or a CAN bus, the IMU on its own port."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path

from tensegrity_roll.hal.backends.registry import actuators_from_config, imu_from_config
from tensegrity_roll.hal.interfaces import Actuators, Imu, PortAbsentError
from tensegrity_roll.onboard.app.named import FOLDERS
from tensegrity_roll.onboard.app.run_config import BusSpec
from tensegrity_roll.onboard.model.structure import Structure


def open_hal(bus: BusSpec, structure: Structure, clock: Callable[[], float],
             source: str = "") -> tuple[Actuators, Imu]:  # fmt: skip
    """Configured actuators (their port or bus open, not yet active) and an open IMU, the IMU's
    port opened first; HalError names a port or bus that cannot be opened, and one that is not
    there at all (PortAbsentError, decided where it is opened) also says to start the devices
    first (for the run config file `source`). Nothing is left open when it raises."""
    with start_hinted(source):
        actuators = actuators_from_config(bus.hal, structure, clock, where="run config: hal")
        imu = imu_from_config(bus.imu, where="run config: imu")
        try:
            actuators.configure()
        except BaseException:
            imu.close()
            raise
    return actuators, imu


@contextlib.contextmanager
def start_hinted(source: str) -> Iterator[None]:
    """A PortAbsentError raised inside gets `start_hint(source)` appended (the devices of the run
    config file `source`, or the bus flags when it is empty)."""
    try:
        yield
    except PortAbsentError as error:
        raise PortAbsentError(f"{error}; {start_hint(source)}") from None


def start_hint(source: str) -> str:
    """How to start the devices of the run config file `source` (a shipped one by its name; none
    given: the emulator's config is to be named)."""
    if not source:
        return "are the robot's devices on? (emulated: start `tensegrity emulate --config CONFIG` first)"
    name = Path(source).stem if Path(source).parent == FOLDERS["config"] else source
    return f"are the robot's devices on? (emulated: start `tensegrity emulate --config {name}` first)"
