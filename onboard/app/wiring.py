"""The HAL a run config names: actuators on a serial port or a CAN bus, the IMU on its own port."""

from __future__ import annotations

from collections.abc import Callable

from tensegrity_roll.hal.backends.registry import actuators_from_config, imu_from_config
from tensegrity_roll.hal.interfaces import Actuators, Imu
from tensegrity_roll.onboard.app.run_config import BusSpec
from tensegrity_roll.onboard.model.structure import Structure


def open_hal(bus: BusSpec, structure: Structure, clock: Callable[[], float]) -> tuple[Actuators, Imu]:
    """Unconfigured actuators and an open IMU; HalError names a port or bus that cannot be opened."""
    return (actuators_from_config(bus.hal, structure, clock, where="run config: hal"),
            imu_from_config(bus.imu, where="run config: imu"))  # fmt: skip
