"""The HAL a run config names: actuators on a serial port or a CAN bus, the IMU on its own port."""

from __future__ import annotations

from collections.abc import Callable

from tensegrity_roll.hal.backends.can_backend import CanActuators
from tensegrity_roll.hal.backends.serial_backend import SerialActuators, SerialImu
from tensegrity_roll.hal.interfaces import Actuators, Imu
from tensegrity_roll.onboard.app.run_config import BusSpec
from tensegrity_roll.onboard.model.structure import Structure


def open_hal(bus: BusSpec, structure: Structure, clock: Callable[[], float]) -> tuple[Actuators, Imu]:
    """Unconfigured actuators and an open IMU; HalError names a port or bus that cannot be opened."""
    if bus.kind == "can":
        actuators: Actuators = CanActuators(structure.d_min, structure.d_max, channel=bus.channel,
                                            interface=bus.interface, bitrate=bus.bitrate, max_speed=bus.max_speed,
                                            clock=clock, bus_options=bus.options)  # fmt: skip
    else:
        assert bus.port is not None
        actuators = SerialActuators(structure.d_min, structure.d_max, url=bus.port, baudrate=bus.baudrate,
                                    max_speed=bus.max_speed, clock=clock)  # fmt: skip
    return actuators, SerialImu(bus.imu_port, bus.imu_baudrate)
