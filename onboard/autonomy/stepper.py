"""The step state machine: REST → DEFORM → ROTATE → STRIKE → RECOVER → REST, plus FAULT and ESTOP.

An explicit transition table, a `tick(inputs, now)` API, no threads. Guards are checked in the
order e-stop > fault > cable failure before the state's own transitions; every state has a
timeout. The machine decides *what phase* the robot is in; the controller decides *what to
command* in each phase.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field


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
    fault_cleared: bool = False
    estop_cleared: bool = False


@dataclass(frozen=True)
class Transition:
    source: State
    target: State
    reason: str
    guard: Callable[[Inputs], bool]


# (source, target, reason, guard), checked in this order for the current state
TABLE: tuple[Transition, ...] = (
    Transition(State.REST, State.ROTATE, "tipping detected (unplanned)", lambda i: i.tipping),
    Transition(State.REST, State.DEFORM, "step requested", lambda i: i.step_requested),
    Transition(State.DEFORM, State.ROTATE, "tipping detected", lambda i: i.tipping),
    Transition(State.DEFORM, State.STRIKE, "strike detected", lambda i: i.strike),
    Transition(State.ROTATE, State.STRIKE, "strike detected", lambda i: i.strike),
    Transition(State.ROTATE, State.RECOVER, "landed without a detected strike", lambda i: i.landed),
    Transition(State.STRIKE, State.RECOVER, "landed", lambda i: i.landed),
    Transition(State.RECOVER, State.ROTATE, "tipping detected (chained step)", lambda i: i.tipping),
    Transition(State.RECOVER, State.REST, "recovered to neutral", lambda i: i.at_targets and i.at_rest),
    Transition(State.FAULT, State.RECOVER, "fault cleared", lambda i: i.fault_cleared),
    Transition(State.ESTOP, State.FAULT, "e-stop cleared", lambda i: i.estop_cleared),
)
TIMEOUTS: dict[State, float] = {  # s in the state before the timeout transition
    State.DEFORM: 20.0,
    State.ROTATE: 4.0,
    State.STRIKE: 3.0,
    State.RECOVER: 20.0,
}
ON_TIMEOUT: dict[State, tuple[State, str]] = {
    State.DEFORM: (State.RECOVER, "timeout: no tip"),
    State.ROTATE: (State.RECOVER, "timeout: no strike"),
    State.STRIKE: (State.RECOVER, "timeout: no landing"),
    State.RECOVER: (State.FAULT, "timeout: not recovered"),
}
MOTION_STATES = (State.REST, State.DEFORM, State.RECOVER)


@dataclass
class StepMachine:
    state: State = State.REST
    entered: float = 0.0
    timeouts: dict[State, float] = field(default_factory=lambda: dict(TIMEOUTS))

    def tick(self, inputs: Inputs, now: float) -> list[tuple[State, State, str]]:
        """Apply at most one transition; returns [(from, to, reason)] (empty when none)."""
        target = self._guarded(inputs)
        if target is None:
            for transition in TABLE:
                if transition.source is self.state and transition.guard(inputs):
                    target = (transition.target, transition.reason)
                    break
        if target is None and self.state in self.timeouts and now - self.entered >= self.timeouts[self.state]:
            target = ON_TIMEOUT[self.state]
        if target is None or target[0] is self.state:
            return []
        source, self.state, self.entered = self.state, target[0], now
        return [(source, target[0], target[1])]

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
