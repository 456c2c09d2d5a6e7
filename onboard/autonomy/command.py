"""Command: the actuator lengths for the phase the robot is in, sent every tick.

* The **targets** are the neutral (jammed cables at their held lengths) or a step's policy.
* Entering DEFORM starts a **ramp**: every cable moves on a straight line in length space from
  where it was commanded to the policy and all arrive together, the fastest at `deform_speed`
  m/s, so the shape passes only through blends of the two.
* **At targets**: every cable not broken within `at_target_tolerance` m of its target.
  **Settled**: in DEFORM, at targets for `deform_settle` s — the policy did not tip the robot
  (the stepper's `Inputs.settled`).
* `send` commands every cable that is not broken, every tick (so the boards' watchdogs stay fed);
  in FAULT and ESTOP it sends HOLD instead (every actuator stops where it is) while the link
  works, counted in `holds_in_fault`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tensegrity_roll.hal.interfaces import Actuators
from tensegrity_roll.onboard.autonomy.stepper import State


@dataclass(frozen=True)
class CommandConfig:
    deform_speed: float = 0.04  # m/s of the fastest cable during the ramp to a policy
    at_target_tolerance: float = 1.5e-3  # m
    deform_settle: float = 2.0  # s at the policy's lengths without a tip: the step failed


def with_jams(lengths: np.ndarray, jammed: dict[int, float]) -> np.ndarray:
    """(C,) m: a copy of `lengths` with each jammed cable at its held length."""
    lengths = np.array(lengths, dtype=float)
    for cable, value in jammed.items():
        lengths[cable] = value
    return lengths


class Commander:
    """See the module docstring; `targets` (C,) m are the lengths the phase asks for."""

    def __init__(self, neutral: np.ndarray, config: CommandConfig) -> None:
        self.config = config
        self.targets = np.array(neutral, dtype=float)
        self._ramp: tuple[float, np.ndarray, np.ndarray] | None = None  # (start time s, from, to)
        self._at_targets_since: float | None = None
        self.holds_in_fault = 0

    def begin_step(self, now: float, lengths: np.ndarray) -> None:
        """Ramp from the current targets to a policy's `lengths` (C,) m, starting `now`."""
        self._at_targets_since = None
        final = np.array(lengths, dtype=float)
        self._ramp = (now, self.targets.copy(), final)
        self.targets = final

    def resume(self, now: float, lengths: np.ndarray) -> None:
        """Go on with the step's ramp from the measured `lengths` (C,) m, where a stall held the
        actuators: a straight line from there to the policy, starting `now`."""
        self._at_targets_since = None
        self._ramp = (now, np.array(lengths, dtype=float), self.targets.copy())

    def hold(self, lengths: np.ndarray) -> None:
        """New targets (C,) m at once (the neutral at a strike and in recovery); the step's ramp is
        over (a later DEFORM without a new step would hold these, never the old step's lengths)."""
        self.targets = np.array(lengths, dtype=float)
        self._ramp = None

    def at_targets(self, lengths: np.ndarray, broken: np.ndarray) -> bool:
        """Measured `lengths` (C,) m within tolerance of the targets, `broken` (C,) bool ignored."""
        return bool(np.all((np.abs(lengths - self.targets) < self.config.at_target_tolerance) | broken))

    def settled(self, now: float, state: State, at_targets: bool) -> bool:
        """True once DEFORM has been at its targets for `deform_settle` s (call once per tick)."""
        if state is not State.DEFORM or not at_targets:
            self._at_targets_since = None
            return False
        if self._at_targets_since is None:
            self._at_targets_since = now
        return now - self._at_targets_since >= self.config.deform_settle

    def send(self, now: float, state: State, actuators: Actuators, broken: set[int]) -> None:
        """Command the phase's lengths (the ramp's point in DEFORM); HOLD in FAULT or ESTOP."""
        if state in (State.FAULT, State.ESTOP):
            actuators.hold()
            self.holds_in_fault += 1
            return
        lengths = self.targets
        if state is State.DEFORM and self._ramp is not None:
            start_time, start, final = self._ramp
            duration = float(np.abs(final - start).max()) / self.config.deform_speed
            fraction = 1.0 if duration <= 0 else min(1.0, (now - start_time) / duration)
            lengths = start + fraction * (final - start)
        actuators.command({c: float(v) for c, v in enumerate(lengths) if c not in broken})
