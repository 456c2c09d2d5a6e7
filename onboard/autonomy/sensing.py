"""Read: one snapshot of the HAL per control tick (the first stage of `Controller.tick`).

Everything the later stages (failure monitor, detector, state machine, planner, command) know of
the hardware comes from one `Reading`, taken at the start of the tick; the HAL's latched faults
are read here by their `Fault` names and nowhere else in the autonomy layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tensegrity_roll.hal.interfaces import Actuators, Imu, ImuSample
from tensegrity_roll.hal.safety import Fault


@dataclass(frozen=True)
class Reading:
    """The HAL at one tick. Arrays are (C,) per cable."""

    lengths: np.ndarray  # m, measured
    velocity: np.ndarray  # m/s
    tensions: np.ndarray  # N, estimated
    imu: list[ImuSample]  # samples since the previous tick, oldest first
    estop: bool  # the e-stop is latched
    fault: str | None  # a latched fault other than the e-stop, when any fault blocks motion
    blocks_motion: bool  # some latched fault (e-stop included) blocks motion


def read(actuators: Actuators, imu: Imu) -> Reading:
    """Actuator feedback (which may latch STALE_FEEDBACK), then the latched faults, then the IMU."""
    states = actuators.read()
    active = actuators.faults.active
    blocking = [name for name in active if name != Fault.ESTOP]
    blocks = actuators.faults.blocks_motion
    return Reading(
        lengths=np.array([s.length for s in states]),
        velocity=np.array([s.velocity for s in states]),
        tensions=np.array([s.tension for s in states]),
        imu=imu.samples(),
        estop=Fault.ESTOP in active,
        fault=blocking[0] if blocking and blocks else None,
        blocks_motion=blocks,
    )
