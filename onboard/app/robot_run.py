"""The run on the robot: activate the HAL, find the base, tick the controller at a fixed rate.

`RobotRun(config).execute(stop, max_seconds, progress)` returns (summary, exit status). The base
is identified and the controller built before the HAL is activated, so the first tick follows the
activation at once (a board's watchdog wants a command every 100 ms from then on). The loop
runs on the monotonic clock; a tick that comes late is not made up for (the next one is due a
period after it), and `loop` in the summary reports the ticks and the longest gap between two
ticks, s. A stop request (SIGINT/SIGTERM, `stop_signals`) ends the loop at the next tick; every
ending holds the actuators, writes the summary to the log and returns the exit status of
`exit_codes`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

from tensegrity_roll.hal.calibration import load_calibration
from tensegrity_roll.hal.interfaces import Actuators, HalError, Imu, ImuSample
from tensegrity_roll.onboard.app import exit_codes
from tensegrity_roll.onboard.app.run_config import RunConfig
from tensegrity_roll.onboard.app.stop_signals import StopSignals
from tensegrity_roll.onboard.app.wiring import open_hal
from tensegrity_roll.onboard.autonomy.base_finder import resting_base
from tensegrity_roll.onboard.autonomy.controller import Controller
from tensegrity_roll.onboard.autonomy.runlog import RunLog
from tensegrity_roll.onboard.core.errors import DeviceFaultError, TensegrityError
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import PolicyLibrary, load_libraries, load_library

BASE_WINDOW = 0.3  # s of IMU samples averaged to identify the base
BASE_DEADLINE = 3.0  # s to wait for them


@dataclass
class LoopStats:
    ticks: int = 0
    max_gap: float = 0.0  # s between the starts of two ticks
    late: int = 0  # ticks that started more than one period after the previous one

    def as_dict(self) -> dict:
        return {"ticks": self.ticks, "max_gap_s": round(self.max_gap, 4), "late_ticks": self.late}


class RobotRun:
    """One run of a run config; see the module docstring."""

    def __init__(self, config: RunConfig, clock: Callable[[], float] = time.monotonic) -> None:
        self.config, self.clock = config, clock
        self.library = self._library()
        self.loop = LoopStats()
        self._boot = 0  # fault records of the activation (boot latches cleared) come before this index

    def _library(self) -> PolicyLibrary:
        structure = self.config.structure
        library = load_library(self.config.library, structure) if self.config.library else load_libraries(structure, [])
        for atlas in self.config.atlas:
            for policy in load_library(atlas, structure).policies:
                library.add(policy)
        return library

    def execute(self, stop: StopSignals, max_seconds: float, progress: Callable[[str], None]) -> tuple[dict, int]:
        config, structure = self.config, self.config.structure
        actuators, imu = open_hal(config.bus, structure, self.clock, config.source)
        if config.calibration is not None:
            actuators.calibration = load_calibration(config.calibration, structure.name, structure.n_cables)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        log = RunLog(config.log / f"robot-{stamp}-{os.getpid()}.jsonl", sync=False)  # no fsync stalls in the loop
        controller: Controller | None = None
        outcome, code = "activation failed", exit_codes.DEVICE_FAULT
        try:
            base = config.start if config.start is not None else self._find_base(imu, stop)
            if base is None and stop.requested is not None:
                return self._summary(log, None, actuators, "stopped", stop.exit_code), stop.exit_code
            if base is None:
                message = f"no IMU sample within {BASE_DEADLINE} s (is the IMU connected and powered?)"
                log.write(self.clock(), "fault", name="IMU_SILENT", detail=message)
                progress(f"fault IMU_SILENT: {message}")
                return self._summary(log, None, actuators, "fault: IMU_SILENT", code), code
            controller = Controller(structure, self.library, actuators, imu, log, base, config.controller)
            try:  # last: from here on the boards' watchdogs want a command every tick
                actuators.activate()
            except HalError as error:
                log.write(self.clock(), "fault", name="ACTIVATION_FAILED", detail=str(error))
                progress(f"fault ACTIVATION_FAILED: {error}")
                return self._summary(log, None, actuators, outcome, code), code
            self._boot = len(actuators.faults.log)
            progress(f"activated: {len(actuators.boards)} board(s) on {config.bus.kind}")
            log.write(self.clock(), "start", robot=structure.name, config=config.source, hal=config.bus.kind,
                      base=list(structure.faces[base].nodes), base_from="config" if config.start is not None
                      else "imu", goal=list(config.controller.goal), steps=config.controller.max_steps)  # fmt: skip
            progress(f"ready: standing on {list(structure.faces[base].nodes)}")
            self._loop(controller, stop, max_seconds, progress)
            outcome = controller.done or ("stopped" if stop.requested else "time limit")
            code = stop.exit_code or exit_codes.for_outcome(outcome)
        except DeviceFaultError as error:  # a device that does not answer: a fault, not bad input
            outcome, code = f"fault: {error}", exit_codes.DEVICE_FAULT
            progress(f"fault: {error}")
        except TensegrityError as error:
            outcome, code = f"error: {error}", exit_codes.USAGE
            progress(f"error: {error}")
        finally:
            if controller is not None:
                controller.close()
            actuators.shutdown()
            imu.close()
        return self._summary(log, controller, actuators, outcome, code), code

    def _find_base(self, imu: Imu, stop: StopSignals) -> int | None:
        """The base polygon from the IMU at rest (nothing is commanded yet); None when stopped or
        when the IMU sent no sample by the deadline (a device fault); TensegrityError when its
        samples fit no face."""
        structure = self.config.structure
        shape = relax(structure).positions[0]
        samples: list[ImuSample] = []
        deadline = self.clock() + BASE_DEADLINE
        while self.clock() < deadline and stop.requested is None:
            samples += imu.samples()
            if samples and samples[-1].time - samples[0].time >= BASE_WINDOW:
                face = resting_base(structure, shape, samples)
                if face is not None:
                    return face
                samples = samples[len(samples) // 2 :]
            time.sleep(1.0 / self.config.rate_hz)
        if not samples or stop.requested is not None:
            return None
        raise TensegrityError("cannot identify the base polygon from the IMU (is the robot at rest on a face?): "
                              "name it as `start` in the run config")  # fmt: skip

    def _loop(self, controller: Controller, stop: StopSignals, max_seconds: float,
              progress: Callable[[str], None]) -> None:  # fmt: skip
        period = 1.0 / self.config.rate_hz
        began = previous = self.clock()
        due = began
        reported = failures = 0
        faults = self._boot
        while controller.done is None and stop.requested is None and self.clock() - began < max_seconds:
            now = self.clock()
            if self.loop.ticks:
                gap = now - previous
                self.loop.max_gap = max(self.loop.max_gap, gap)
                self.loop.late += gap > 2 * period
            previous = now
            controller.tick(now)
            self.loop.ticks += 1
            for landing in controller.landings[reported:]:
                progress(f"step {controller.steps_attempted}: landed on {landing['kind']} {landing['face']}"
                         f"{' (chained)' if landing['chained'] else ''}")  # fmt: skip
            reported = len(controller.landings)
            for record in controller.actuators.faults.log[faults:]:
                progress(f"fault {record.name} {record.event}{': ' + record.detail if record.detail else ''}")
            faults = len(controller.actuators.faults.log)
            for failure in controller.failures[failures:]:
                progress(f"failure {failure['kind']} {failure.get('cable', '')}".rstrip())
            failures = len(controller.failures)
            due = max(due + period, self.clock())
            time.sleep(max(0.0, due - self.clock()))

    def _summary(self, log: RunLog, controller: Controller | None, actuators: Actuators, outcome: str,
                 code: int) -> dict:  # fmt: skip
        summary = controller.summary() if controller is not None else {}
        records = actuators.faults.log
        raised = [r.name for r in records[self._boot :] if r.event == "raised"]
        boot = sorted({r.name for r in records[: self._boot] if r.event == "cleared"})
        summary.update(outcome=outcome, exit_code=code, robot=self.config.structure.name, hal=self.config.bus.kind,
                       loop=self.loop.as_dict(), hal_faults_raised=raised, boot_latches_cleared=boot,
                       log=str(log.path))  # fmt: skip
        log.write(self.clock(), "summary", **summary)
        log.close()
        return summary
