"""The controller's view of the HAL's faults: recovery, logging, and which faults end a run.

Every tick `update(now)` applies the HAL's recovery policy (`Actuators.recover`: a stall that has
ended clears, then a latched board watchdog), raises IMU_LOST when the IMU's link has failed, and
writes every fault the HAL raised or cleared since the last tick to the run log (`fault` events
with `source: hal`, `change: raised|cleared` and `at`, the HAL's time of it). `fatal` names a
fault that never clears on its own (LINK_LOST, BUS_OFF, IMU_LOST, OVERCURRENT, DEVICE_FAULT): the
run ends on it at once. `healthy` is False while any motion-blocking fault is latched; the
failure monitor then judges neither jams nor breaks (stale or held feedback is no evidence).
"""

from __future__ import annotations

from tensegrity_roll.hal.interfaces import RECOVERABLE, Actuators, Imu
from tensegrity_roll.hal.safety import MOTION_BLOCKING
from tensegrity_roll.onboard.autonomy.runlog import RunLog

CLEARED_BY_POLICY = (*RECOVERABLE, "WATCHDOG")
NOT_FATAL = (*CLEARED_BY_POLICY, "ESTOP")  # ESTOP has its own state and ending


class LinkMonitor:
    """See the module docstring."""

    def __init__(self, actuators: Actuators, imu: Imu, log: RunLog) -> None:
        self.actuators, self.imu, self.log = actuators, imu, log
        self._logged = 0

    def update(self, now: float) -> None:
        faults = self.actuators.faults
        if self.imu.fault is not None:
            faults.raise_fault("IMU_LOST", self.imu.fault)
        self.actuators.recover()
        for record in faults.log[self._logged :]:
            self.log.write(now, "fault", name=record.name, change=record.event, detail=record.detail, source="hal",
                           at=record.time)  # fmt: skip
        self._logged = len(faults.log)

    @property
    def fatal(self) -> str | None:
        """A latched fault that ends the run (never cleared by the policy), or None."""
        active = self.actuators.faults.active
        return next((name for name in active if name in MOTION_BLOCKING and name not in NOT_FATAL), None)

    @property
    def healthy(self) -> bool:
        return not self.actuators.faults.blocks_motion
