"""The HAL a run config names: actuators on a serial port or a CAN bus, the IMU on its own port."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from tensegrity_roll.hal.backends.registry import actuators_from_config, imu_from_config
from tensegrity_roll.hal.interfaces import Actuators, Imu, PortAbsentError
from tensegrity_roll.onboard.app.named import FOLDERS
from tensegrity_roll.onboard.app.run_config import BusSpec
from tensegrity_roll.onboard.model.structure import Structure


def open_hal(bus: BusSpec, structure: Structure, clock: Callable[[], float],
             source: str = "") -> tuple[Actuators, Imu]:  # fmt: skip
    """Unconfigured actuators and an open IMU; HalError names a port or bus that cannot be opened,
    and one that is not there at all (PortAbsentError, decided where it is opened) also says to
    start the devices first (for the run config file `source`)."""
    try:
        return (actuators_from_config(bus.hal, structure, clock, where="run config: hal"),
                imu_from_config(bus.imu, where="run config: imu"))  # fmt: skip
    except PortAbsentError as error:
        raise PortAbsentError(f"{error}; {start_hint(source)}") from None


def start_hint(source: str) -> str:
    """How to start the devices of the run config file `source` (a shipped one by its name)."""
    name = Path(source).stem if Path(source).parent == FOLDERS["config"] else source
    return f"are the robot's devices on? (emulated: start `tensegrity emulate --config {name}` first)"
