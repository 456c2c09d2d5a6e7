"""The step state machine: REST → DEFORM → ROTATE → STRIKE → RECOVER → REST, plus FAULT and ESTOP.

An explicit transition table, a `tick(inputs, now)` API, no threads. Guards are checked in the
order e-stop > fault > cable failure before the state's own transitions; every motion state has a
timeout (`StepperConfig`, s). The ROTATE and STRIKE timeouts judge a tip only once the robot is
at rest (or `rest_wait` s after the timeout at the latest): a robot still rolling may yet land,
and its step must not count as failed and as completed. The machine decides *what phase* the robot is in; the controller
decides *what to command* in each phase. Every change of state goes through `tick`: a caller
that wants a transition sets the `Inputs` field that guards it.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field, fields

from tensegrity_roll.onboard.core.errors import TensegrityError


class State(enum.Enum):
    REST = "REST"
    DEFORM = "DEFORM"
    ROTATE = "ROTATE"
    STRIKE = "STRIKE"
    RECOVER = "RECOVER"
    FAULT = "FAULT"
    ESTOP = "ESTOP"


@dataclass(frozen=True)
class Inputs:
    """What the controller knows at a tick."""

    estop: bool = False
    fault: str | None = None  # a latched HAL fault that blocks motion
    cable_failure: bool = False  # a new cable failure was flagged
    step_requested: bool = False  # the controller has a policy and wants to step
    tipping: bool = False
    strike: bool = False
    landed: bool = False
    at_rest: bool = False
    at_targets: bool = False  # actuators reached their commanded lengths
    settled: bool = False  # DEFORM: at the policy's lengths for the settle time and no tip
    fault_cleared: bool = False
    resume: bool = False  # FAULT: a short stall interrupted DEFORM; its step may go on
    estop_cleared: bool = False


@dataclass(frozen=True)
class Transition:
    source: State
    target: State
    reason: str
    guard: Callable[[Inputs], bool]


NO_TIP = "no tip at the policy"
TIMEOUT_NO_TIP = "timeout: no tip"
STEP_FAILED = frozenset({NO_TIP, TIMEOUT_NO_TIP})  # reasons of a DEFORM → RECOVER that mean the step failed
STILL_ON_BASE = "at rest on its base: no tip"  # ROTATE → RECOVER: the tip the detector saw did not happen

# (source, target, reason, guard), checked in this order for the current state
TABLE: tuple[Transition, ...] = (
    Transition(State.REST, State.ROTATE, "tipping detected (unplanned)", lambda i: i.tipping),
    Transition(State.REST, State.DEFORM, "step requested", lambda i: i.step_requested),
    Transition(State.DEFORM, State.ROTATE, "tipping detected", lambda i: i.tipping),
    Transition(State.DEFORM, State.STRIKE, "strike detected", lambda i: i.strike),
    Transition(State.DEFORM, State.RECOVER, "landed without a detected tip", lambda i: i.landed),
    Transition(State.DEFORM, State.RECOVER, NO_TIP, lambda i: i.settled),
    Transition(State.ROTATE, State.STRIKE, "strike detected", lambda i: i.strike),
    Transition(State.ROTATE, State.RECOVER, "landed without a detected strike", lambda i: i.landed),
    Transition(State.ROTATE, State.RECOVER, STILL_ON_BASE, lambda i: i.at_rest and not i.tipping),
    Transition(State.STRIKE, State.RECOVER, "landed", lambda i: i.landed),
    Transition(State.RECOVER, State.ROTATE, "tipping detected (chained step)", lambda i: i.tipping),
    Transition(State.RECOVER, State.REST, "recovered to neutral", lambda i: i.at_targets and i.at_rest),
    Transition(State.FAULT, State.DEFORM, "fault cleared: step resumed", lambda i: i.fault_cleared and i.resume),
    Transition(State.FAULT, State.RECOVER, "fault cleared", lambda i: i.fault_cleared),
    Transition(State.ESTOP, State.FAULT, "e-stop cleared", lambda i: i.estop_cleared),
)


@dataclass(frozen=True)
class StepperConfig:
    """Seconds in a state before its timeout transition (`ON_TIMEOUT`); `rest_wait`: the longest a
    ROTATE or STRIKE timeout waits beyond its time for the robot to be at rest (`WAIT_FOR_REST`)."""

    deform: float = 20.0
    rotate: float = 4.0
    strike: float = 3.0
    recover: float = 20.0
    rest_wait: float = 6.0

    def timeouts(self) -> dict[State, float]:
        return {State.DEFORM: self.deform, State.ROTATE: self.rotate, State.STRIKE: self.strike,
                State.RECOVER: self.recover}  # fmt: skip

    @classmethod
    def from_dict(cls, data: dict | None) -> StepperConfig:
        """Config from a mapping of state name (lower case) to seconds; a bad key or value is an
        error naming it."""
        if data is not None and not isinstance(data, dict):
            raise TensegrityError(f"stepper config: expected a mapping of state to seconds, got {data!r}")
        known = {f.name for f in fields(cls)}
        values = {}
        for key, value in (data or {}).items():
            if key not in known:
                raise TensegrityError(f"stepper config: unknown key {key!r} (known: {', '.join(sorted(known))})")
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < float("inf"):
                raise TensegrityError(f"stepper config: {key} must be a positive number of seconds, got {value!r}")
            values[key] = float(value)
        return cls(**values)


TIMEOUTS: dict[State, float] = StepperConfig().timeouts()  # the defaults, s
ON_TIMEOUT: dict[State, tuple[State, str]] = {
    State.DEFORM: (State.RECOVER, TIMEOUT_NO_TIP),
    State.ROTATE: (State.RECOVER, "timeout: no strike"),
    State.STRIKE: (State.RECOVER, "timeout: no landing"),
    State.RECOVER: (State.FAULT, "timeout: not recovered"),
}
MOTION_STATES = (State.REST, State.DEFORM, State.RECOVER)
WAIT_FOR_REST = (State.ROTATE, State.STRIKE)  # their timeouts fire at rest (`StepperConfig.rest_wait`)


@dataclass
class StepMachine:
    """The machine's state and when it was entered (s); `timeouts` from `StepperConfig.timeouts()`,
    `rest_wait` s from `StepperConfig.rest_wait`."""

    state: State = State.REST
    entered: float = 0.0
    timeouts: dict[State, float] = field(default_factory=lambda: dict(TIMEOUTS))
    rest_wait: float = StepperConfig.rest_wait

    def tick(self, inputs: Inputs, now: float) -> list[tuple[State, State, str]]:
        """Apply at most one transition; returns [(from, to, reason)] (empty when none)."""
        target = self._guarded(inputs)
        if target is None:
            for transition in TABLE:
                if transition.source is self.state and transition.guard(inputs):
                    target = (transition.target, transition.reason)
                    break
        if target is None and self._timed_out(inputs, now):
            target = ON_TIMEOUT[self.state]
        if target is None:
            return []
        source, self.state, self.entered = self.state, target[0], now
        return [(source, target[0], target[1])]

    def _timed_out(self, inputs: Inputs, now: float) -> bool:
        """The state's timeout has passed — for ROTATE and STRIKE, with the robot at rest or
        `rest_wait` s later still."""
        if self.state not in self.timeouts:
            return False
        late = now - self.entered - self.timeouts[self.state]
        return late >= 0 and (self.state not in WAIT_FOR_REST or inputs.at_rest or late >= self.rest_wait)

    def _guarded(self, inputs: Inputs) -> tuple[State, str] | None:
        if inputs.estop and self.state is not State.ESTOP:
            return State.ESTOP, "e-stop"
        if self.state is State.ESTOP:
            return None
        if inputs.fault and self.state is not State.FAULT:
            return State.FAULT, f"fault: {inputs.fault}"
        if inputs.cable_failure and self.state in (State.REST, State.DEFORM):
            return State.RECOVER, "cable failure"
        return None
