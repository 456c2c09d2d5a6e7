"""Conformance checks for one actuator board, from docs/hal-protocol.md, through documented messages only.

Each check drives a `BoardWire` paced by a `Pacer` (one control period per `step()`: 20 ms of
wall clock on a real board, of simulated time on the package's emulators) and returns a
`CheckResult`: every expectation with its outcome, and what was measured (times in s, lengths
in m). The checks run in order on a freshly booted board and leave it HOLDING with its errors
cleared. `STEP` (m, negative: shorter) is how far tracking moves each slot; keep it inside the
actuators' travel.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from tensegrity_roll.hal.conformance.wire import BoardWire
from tensegrity_roll.hal.wire import can_protocol as cp

PERIOD = 0.02  # s, the control period
WATCHDOG = 0.1  # s, the documented device watchdog
STEP = -0.002  # m
TOLERANCE = 2e-4  # m: a slot has reached its target
E = cp.ERRORS


class Pacer(abc.ABC):
    """Lets one control period pass (then polls the wire)."""

    @abc.abstractmethod
    def clock(self) -> float: ...

    @abc.abstractmethod
    def step(self) -> None: ...


class WallPacer(Pacer):
    """Real time: a board in another process or on a real bus."""

    def __init__(self, wire: BoardWire) -> None:
        self.wire = wire
        self.next = time.monotonic()

    def clock(self) -> float:
        return time.monotonic()

    def step(self) -> None:
        self.next = max(self.next + PERIOD, time.monotonic() - PERIOD)
        while (left := self.next - time.monotonic()) > 0:
            self.wire.poll()
            time.sleep(min(left, 0.002))
        self.wire.poll()


@dataclass
class CheckResult:
    name: str
    expectations: list[tuple[bool, str]] = field(default_factory=list)
    figures: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(ok for ok, _ in self.expectations)

    def expect(self, ok: bool, text: str) -> bool:
        self.expectations.append((bool(ok), text))
        return bool(ok)

    def to_dict(self) -> dict:
        return {"name": self.name, "passed": self.passed, "figures": self.figures,
                "expectations": [{"ok": ok, "text": text} for ok, text in self.expectations]}  # fmt: skip


class Session:
    """The wire, its pacer and helpers shared by the checks."""

    def __init__(self, wire: BoardWire, pacer: Pacer, step: float = STEP) -> None:
        self.wire, self.pacer, self.step_m = wire, pacer, step
        self.keepalive: Callable[[], None] | None = None

    @property
    def heard(self):
        return self.wire.heard

    def run(self, seconds: float, until: Callable[[], bool] | None = None) -> float | None:
        """Let `seconds` pass (re-sending the keep-alive every period); the time at which `until`
        first held, or None."""
        start = self.pacer.clock()
        while self.pacer.clock() - start < seconds - 1e-9:
            if self.keepalive is not None:
                self.keepalive()
            self.pacer.step()
            if until is not None and until():
                return self.pacer.clock()
        return None

    def track(self, targets: list[float | None]) -> None:
        """Keep sending a tracking SETPOINT with `targets` every period."""
        self.keepalive = lambda: self.wire.send_setpoint(cp.MODE_TRACK, targets)

    def quiet(self) -> None:
        self.keepalive = None

    def hold_and_clear(self) -> None:
        self.quiet()
        self.wire.send_setpoint(cp.MODE_HOLD, [None] * self.wire.slots)
        self.wire.send_clear()
        self.run(3 * PERIOD)

    def beat(self, seconds: float = 0.25) -> dict | None:
        """A heartbeat sent after now (waits up to `seconds`)."""
        count = self.heard.stream("HEARTBEAT").frames
        self.run(seconds, lambda: self.heard.stream("HEARTBEAT").frames > count)
        return self.heard.heartbeat if self.heard.stream("HEARTBEAT").frames > count else None

    def window(self) -> list[tuple[float, float]]:
        """Limits ±5 steps around the measured lengths."""
        span = 5 * abs(self.step_m)
        return [(max(0.0, v - span), v + span) for v in self.heard.lengths[: self.wire.slots]]

    def moved(self, before: list[float]) -> float:
        return max(abs(a - b) for a, b in zip(before, self.heard.lengths, strict=False))


def check_startup(s: Session) -> CheckResult:
    r = CheckResult("start-up")
    began = s.pacer.clock()
    fed = s.run(1.0, lambda: s.heard.stream("HEARTBEAT").frames > 0 and s.heard.status is not None)
    if not r.expect(fed is not None, "feedback and a heartbeat arrive within 1 s, before any command"):
        return r
    r.figures["first_heard_s"] = round(fed - began, 3)
    beat = s.heard.heartbeat
    r.expect(beat["version"] == cp.PROTOCOL_VERSION, f"heartbeat version {beat['version']} is {cp.PROTOCOL_VERSION}")
    r.expect(beat["state"] == cp.STATE_IDLE and s.heard.status == cp.STATE_IDLE,
             f"boots IDLE (heartbeat state {beat['state']}, feedback status {s.heard.status})")  # fmt: skip
    r.expect(beat["errors"] == 0, f"no error bits at boot (0x{beat['errors']:04x})")
    r.expect(beat["limited"] == 0, f"no limits at boot ({beat['limited']} slots limited)")
    before = list(s.heard.lengths)
    s.run(3 * WATCHDOG)
    r.expect(not s.heard.errors & E["WATCHDOG"] and s.heard.status == cp.STATE_IDLE,
             f"{3 * WATCHDOG:.1f} s without commands in IDLE latch no WATCHDOG")  # fmt: skip
    r.expect(s.moved(before) < TOLERANCE, f"nothing moves in IDLE ({s.moved(before):.5f} m)")
    streams = s.heard.streams
    for name in ("FEEDBACK_LENGTH", "FEEDBACK", "HEARTBEAT"):
        if name in streams and len(streams[name].times) > 3:
            times = streams[name].times
            r.figures[f"{name.lower()}_hz"] = round((len(times) - 1) / (times[-1] - times[0]), 1)
    return r


def check_limits(s: Session) -> CheckResult:
    r = CheckResult("limits refused")
    slots = s.wire.slots
    before = list(s.heard.lengths)
    target = [v + s.step_m for v in before[:slots]]
    s.wire.send_setpoint(cp.MODE_TRACK, target)
    s.run(5 * PERIOD)
    beat = s.beat()
    r.expect(beat is not None and beat["errors"] & E["LIMIT_REFUSED"], "a tracking SETPOINT before LIMITS is refused")
    r.expect(s.moved(before) < TOLERANCE, f"nothing moved ({s.moved(before):.5f} m)")
    r.expect(beat is not None and beat["refused"] >= slots, f"refused counts the slots ({beat and beat['refused']})")
    s.wire.send_clear(E["LIMIT_REFUSED"])
    s.wire.send_limits(s.window(), version=cp.PROTOCOL_VERSION + 1)
    beat = s.beat()
    r.expect(beat is not None and beat["errors"] & E["VERSION"] and beat["limited"] == 0,
             "LIMITS of another protocol version are refused (VERSION)")  # fmt: skip
    s.wire.send_clear()
    s.wire.send_limits(s.window())
    beat = s.beat()
    r.expect(beat is not None and beat["limited"] == slots and not beat["errors"],
             f"LIMITS accepted for every slot ({beat and beat['limited']} of {slots})")  # fmt: skip
    outside = list(target)
    outside[0] = before[0] + 20 * abs(s.step_m)
    refused = beat["refused"] if beat else 0
    s.wire.send_setpoint(cp.MODE_TRACK, outside)
    s.run(5 * PERIOD)
    beat = s.beat()
    r.expect(beat is not None and beat["errors"] & E["LIMIT_REFUSED"] and beat["refused"] == (refused + 1) & 0xFF,
             "a SETPOINT with one slot outside its limits is refused (LIMIT_REFUSED, refused + 1)")  # fmt: skip
    r.expect(s.moved(before) < TOLERANCE, f"no slot of the refused frame moved ({s.moved(before):.5f} m)")
    s.hold_and_clear()
    return r


def check_tracking(s: Session) -> CheckResult:
    r = CheckResult("tracking")
    slots = s.wire.slots
    before = list(s.heard.lengths[:slots])
    target = [v + s.step_m for v in before]
    s.track(target)
    began = s.pacer.clock()
    reached = s.run(3.0, lambda: max(abs(a - b) for a, b in zip(target, s.heard.lengths, strict=False)) < TOLERANCE)
    r.expect(s.heard.status == cp.STATE_TRACKING, f"status TRACKING while SETPOINTs flow ({s.heard.status})")
    if r.expect(reached is not None, f"every slot reaches its target within 3 s ({s.step_m * 1e3:+.1f} mm)"):
        r.figures["reach_s"] = round(reached - began, 3)
    keep = [None] * slots
    keep[0] = before[0]
    s.track(keep)  # slot 0 back, the others "no new target"
    s.run(3.0, lambda: abs(s.heard.lengths[0] - before[0]) < TOLERANCE)
    r.expect(abs(s.heard.lengths[0] - before[0]) < TOLERANCE, "slot 0 follows its new target")
    if slots > 1:
        r.expect(abs(s.heard.lengths[1] - target[1]) < TOLERANCE, "a slot sent 0xFFFF keeps its target")
    s.quiet()
    s.wire.send_setpoint(cp.MODE_HOLD, [None] * slots)
    held = list(s.heard.lengths)
    s.run(3 * WATCHDOG)
    r.expect(s.heard.status == cp.STATE_HOLDING, f"a HOLD gives HOLDING ({s.heard.status})")
    r.expect(s.moved(held) < TOLERANCE and not s.heard.errors & E["WATCHDOG"],
             "HOLDING stays put without further SETPOINTs and latches no WATCHDOG")  # fmt: skip
    s.hold_and_clear()
    return r


def _moving(s: Session, seconds: float) -> list[float]:
    """Track one STEP away from the measured lengths for `seconds`; the lengths it started from."""
    start = list(s.heard.lengths[: s.wire.slots])
    s.track([v + s.step_m for v in start])
    s.run(seconds)
    return start


def _ignored_while_latched(s: Session, r: CheckResult, bit: str, state: int, start: list[float],
                           seconds: float) -> None:  # fmt: skip
    """With `bit` latched the board stays in `state` and still while SETPOINTs back to `start`
    keep coming for `seconds`; then the host falls quiet."""
    held = list(s.heard.lengths)
    s.track(start)
    s.run(seconds)
    r.expect(s.moved(held) < TOLERANCE and s.heard.status == state,
             f"SETPOINTs are ignored while {bit} is latched ({s.moved(held):.5f} m, {s.heard.status})")  # fmt: skip
    s.quiet()


def _released(s: Session, r: CheckResult, bit: str, start: list[float]) -> None:
    """CLEAR(`bit`) leaves the board HOLDING, never TRACKING; the next SETPOINT (to `start`) resumes TRACKING."""
    s.wire.send_clear(E[bit])
    beat = s.beat()
    r.expect(beat is not None and not beat["errors"] & E[bit] and beat["state"] == cp.STATE_HOLDING,
             f"CLEAR({bit}) leaves the board HOLDING, never TRACKING")  # fmt: skip
    s.track(start)
    r.expect(s.run(1.0, lambda: s.heard.status == cp.STATE_TRACKING) is not None, "the next SETPOINT resumes TRACKING")


def check_watchdog(s: Session) -> CheckResult:
    r = CheckResult("watchdog")
    start = _moving(s, 0.1)
    s.quiet()
    last = s.pacer.clock()
    tripped = s.run(1.0, lambda: s.heard.status == cp.STATE_HOLDING)
    if r.expect(tripped is not None, "silence while TRACKING gives HOLDING"):
        r.figures["trip_after_last_setpoint_s"] = round(tripped - last, 3)
        r.expect(tripped - last <= WATCHDOG + 3 * PERIOD, f"within {WATCHDOG} s + 3 periods ({tripped - last:.3f} s)")
    beat = s.beat()
    r.expect(beat is not None and beat["errors"] & E["WATCHDOG"], "WATCHDOG latched")
    _ignored_while_latched(s, r, "WATCHDOG", cp.STATE_HOLDING, start, 0.3)
    _released(s, r, "WATCHDOG", start)
    s.run(2.0, lambda: s.moved(start) < TOLERANCE)
    s.hold_and_clear()
    return r


def check_estop(s: Session) -> CheckResult:
    r = CheckResult("e-stop and clear")
    start = _moving(s, 0.06)
    s.wire.send_estop()
    sent = s.pacer.clock()
    stopped = s.run(0.5, lambda: s.heard.status == cp.STATE_ESTOP)
    if r.expect(stopped is not None, "ESTOP (broadcast) gives state ESTOP"):
        r.figures["estop_seen_s"] = round(stopped - sent, 3)
    s.run(2 * PERIOD)
    frames = s.heard.stream("HEARTBEAT").frames
    _ignored_while_latched(s, r, "ESTOP", cp.STATE_ESTOP, start, 0.4)
    r.expect(s.heard.stream("HEARTBEAT").frames > frames and s.heard.errors & E["ESTOP"],
             "heartbeats continue with ESTOP latched")  # fmt: skip
    s.run(3 * WATCHDOG)
    beat = s.beat()
    r.expect(beat is not None and not beat["errors"] & E["WATCHDOG"], "no WATCHDOG during an e-stop")
    _released(s, r, "ESTOP", start)
    s.hold_and_clear()
    s.wire.send_clear(E["ESTOP"], broadcast=True)  # the ESTOP stopped every board on the bus: release them all
    s.run(2 * PERIOD)
    return r


def check_counters(s: Session) -> CheckResult:
    r = CheckResult("counters")
    slots = s.wire.slots
    s.track([None] * slots)
    streams = {name: (st.frames, st.gaps) for name, st in s.heard.streams.items()}
    s.run(1.0)
    for name, stream in s.heard.streams.items():
        if name == "undecodable":
            continue
        frames, gaps = streams.get(name, (0, 0))
        r.figures[f"{name.lower()}_frames_1s"] = stream.frames - frames
        r.expect(stream.gaps == gaps, f"{name}: each frame's counter is the last + 1 ({stream.gaps - gaps} gaps)")
    r.expect(s.heard.stream("undecodable").frames == 0, "every frame from the board decodes")
    s.quiet()
    s.wire.send_setpoint(cp.MODE_TRACK, [None] * slots, skip=4)
    beat = s.beat()
    r.expect(beat is not None and beat["errors"] & E["COUNTER_GAP"], "a jump in the host's counter latches COUNTER_GAP")
    s.wire.send_clear(E["COUNTER_GAP"])
    beat = s.beat()
    r.expect(beat is not None and not beat["errors"] & E["COUNTER_GAP"], "CLEAR(COUNTER_GAP) clears it")
    s.hold_and_clear()
    return r


def check_malformed(s: Session) -> CheckResult:
    r = CheckResult("malformed frames")
    before = list(s.heard.lengths)
    state = s.heard.status
    for name, frame in s.wire.malformed_frames().items():
        s.wire.send_raw(frame)
        beat = s.beat()
        r.expect(beat is not None and beat["errors"] & E["MALFORMED"] and beat["state"] == state,
                 f"{name}: ignored, MALFORMED latched, state unchanged")  # fmt: skip
        s.wire.send_clear(E["MALFORMED"])
        s.run(2 * PERIOD)
    r.expect(s.moved(before) < TOLERANCE, "nothing moved")
    s.wire.send_clear()
    beat = s.beat()
    r.expect(beat is not None and not beat["errors"], "the board still answers: a CLEAR clears every bit")
    s.hold_and_clear()
    return r


CHECKS = (check_startup, check_limits, check_tracking, check_watchdog, check_estop, check_counters, check_malformed)


def run_suite(wire: BoardWire, pacer: Pacer, step: float = STEP) -> list[CheckResult]:
    """Every check in order (a start-up failure stops the rest: nothing else can be trusted)."""
    session = Session(wire, pacer, step)
    results = []
    for check in CHECKS:
        results.append(check(session))
        if check is check_startup and not results[-1].passed:
            break
    return results
