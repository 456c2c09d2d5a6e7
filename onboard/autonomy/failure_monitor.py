"""Failure monitor: broken cables and jammed actuators, from the HAL's feedback and the model.

* A **break**: the model predicts the tension of every cable for the measured lengths (a relaxation
  every `predict_period` s, in the states where the robot stands on its base, `MOTION_STATES`, and
  whenever the IMU says it lies still — a tip that never ended, tilted by a break, included); the
  `CableBreakDetector` flags a cable whose measured tension stays near zero while the model says
  it is taut. The prediction is the smaller of the gravity-free tension (`relax`) and the tension
  with the robot resting on its base under its weight (`ground.settle`): a cable that the weight
  leaves slack is no evidence of a break (after a break the load moves, and an intact cable may go
  slack under the robot's weight), nor is one the gravity-free model leaves slack (the
  quasi-static world has no weight). Masked while rotating or striking (unless at rest) and for
  `mask_after_landing` s after a strike, while a measured length is more than `prediction_drift`
  from the one the last prediction was made at (the actuators moving on), and after each new break
  until the model has predicted again with the new broken set (a cable that goes slack because the
  load moved onto others is not a break); a new break restarts every other cable's debounce, so
  each is judged on the new prediction alone.
* A **jam**: an actuator more than `jam_gap` m from its command and not moving (|v| < 1 mm/s) for
  `jam_time` s; it is held at the length it stopped at.

Neither is judged while a HAL fault blocks motion (stale feedback, a board holding on its
watchdog): held or old readings are no evidence of a jam or a break, so the timers restart. The
prediction runs on a `worker.Worker` (beside the loop on the robot, inline on the bench); the
detector compares against the latest finished one.

Both are latched: `broken` and `jammed` only grow. `update` returns the new failures as records
(`kind`, `cable` index, detail) for the controller to log; the model's shape is the controller's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tensegrity_roll.onboard.autonomy.break_detector import CableBreakDetector
from tensegrity_roll.onboard.autonomy.sensing import Reading
from tensegrity_roll.onboard.autonomy.stepper import MOTION_STATES, State
from tensegrity_roll.onboard.autonomy.worker import Worker
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax

PREDICT_SETTINGS = RelaxSettings(tol=1e-4)  # the tension prediction needs no more
PREDICT_GROUND_TOL = 1e-3  # N, the grounded prediction's largest out-of-balance force


@dataclass(frozen=True)
class MonitorConfig:
    predict_period: float = 0.2  # s between model tension predictions
    mask_after_landing: float = 0.6  # s the break detector stays masked after a strike
    jam_time: float = 0.6  # s an actuator may lag its command before it counts as jammed
    jam_gap: float = 4e-3  # m
    still_speed: float = 1e-3  # m/s: an actuator slower than this is not moving
    prediction_drift: float = 2e-3  # m: a prediction made at lengths this far from today's judges no break


@dataclass(frozen=True)
class NewFailure:
    kind: str  # "cable_break" | "jam"
    cable: int
    detail: dict[str, float]  # break: measured and predicted tension, N; jam: length, m


class FailureMonitor:
    """See the module docstring. `broken` (cable indices) and `jammed` (cable → held length, m)."""

    def __init__(self, structure: Structure, config: MonitorConfig, background: bool = False) -> None:
        self.structure, self.config = structure, config
        self._predictor = Worker(background, "predictor")
        self.broken: set[int] = set()
        self.jammed: dict[int, float] = {}
        self.breaks = CableBreakDetector(structure.n_cables)
        self.predicted = np.zeros(structure.n_cables)  # N, the model's tensions at the last prediction
        self._predicted_at = -np.inf
        self._prediction_current = True  # the last prediction used the broken set of now
        self._predicting_with: frozenset[int] = frozenset()
        self._predicting_lengths = self._predicted_lengths = np.full(structure.n_cables, np.nan)  # m
        self._lag_since = np.full(structure.n_cables, np.nan)

    def broken_mask(self) -> np.ndarray:
        """(C,) bool: the cables flagged broken."""
        return np.array([c in self.broken for c in range(self.structure.n_cables)])

    def update(self, now: float, reading: Reading, state: State, targets: np.ndarray, shape: np.ndarray,
               last_strike: float, base: int, at_rest: bool = False) -> list[NewFailure]:  # fmt: skip
        """New failures at this tick (breaks first, then jams). `targets` (C,) m: the lengths last
        commanded; `shape` (N, 3) m: the model shape to start the prediction from; `last_strike`: s;
        `base`: the face the robot rests on (the grounded prediction's); `at_rest`: the IMU says the
        robot lies still (breaks are judged then in any state)."""
        config = self.config
        if reading.blocks_motion:
            self._lag_since[:] = np.nan
            self.breaks.update(now, reading.tensions, self.predicted, masked=True)
            return []
        due = now - self._predicted_at >= config.predict_period and (state in MOTION_STATES or at_rest)
        if due and self._predictor.start(self._predict, reading.lengths.copy(), shape.copy(), sorted(self.broken),
                                            base):  # fmt: skip
            self._predicted_at = now
            self._predicting_with, self._predicting_lengths = frozenset(self.broken), reading.lengths.copy()
        done, tensions = self._predictor.take()
        if done and tensions is not None:
            self.predicted, self._predicted_lengths = tensions, self._predicting_lengths
            self._prediction_current = self._predicting_with == frozenset(self.broken)
        new = []
        masked = state in (State.ROTATE, State.STRIKE) and not at_rest
        masked |= now - last_strike < config.mask_after_landing
        masked |= not self._prediction_current
        # while the actuators move, the prediction is of lengths the cables have left (NaN before the
        # first prediction: masked too)
        broken = self.broken_mask()
        drift = np.abs(reading.lengths - self._predicted_lengths)[~broken]
        masked |= not bool(np.all(drift <= config.prediction_drift))
        predicted = np.where(broken, 0.0, self.predicted)
        for cable in self.breaks.update(now, reading.tensions, predicted, masked):
            if cable not in self.broken:
                self.broken.add(cable)
                new.append(NewFailure("cable_break", cable, {"measured": float(reading.tensions[cable]),
                                                             "predicted": float(self.predicted[cable])}))  # fmt: skip
        if new:  # predict again with the new broken set before any other cable is judged, afresh
            self._prediction_current, self._predicted_at = False, -np.inf
            self.breaks.restart()
        lagging = (np.abs(targets - reading.lengths) > config.jam_gap) & (np.abs(reading.velocity) < config.still_speed)
        lagging &= np.array([c not in self.broken and c not in self.jammed for c in range(self.structure.n_cables)])
        self._lag_since = np.where(lagging, np.where(np.isnan(self._lag_since), now, self._lag_since), np.nan)
        for cable in np.nonzero(lagging & (now - np.nan_to_num(self._lag_since, nan=now) >= config.jam_time))[0]:
            self.jammed[int(cable)] = float(reading.lengths[cable])
            new.append(NewFailure("jam", int(cable), {"length": float(reading.lengths[cable])}))
        return new

    def _predict(self, lengths: np.ndarray, shape: np.ndarray, broken: list[int], base: int) -> np.ndarray | None:
        """(C,) N: the model's tensions at `lengths` — per cable the smaller of the gravity-free one
        and the one resting on `base` under the weight (the gravity-free one alone where that does
        not settle) —, None when the relaxation does not converge."""
        free = relax(self.structure, lengths, start=shape, broken=broken, settings=PREDICT_SETTINGS)
        if not free.converged[0]:
            return None
        grounded = ground.settle(self.structure, free, base, broken=broken, tol=PREDICT_GROUND_TOL).equilibrium
        if not grounded.converged[0]:
            return free.tensions[0]
        return np.minimum(free.tensions[0], grounded.tensions[0])

    def close(self) -> None:
        self._predictor.close()
