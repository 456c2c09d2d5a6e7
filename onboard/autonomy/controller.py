"""The autonomous controller: roll toward a goal, step after step, and keep going after a failure.

Each `tick(now)` (at the control rate, 50 Hz by default): read the HAL, update the IMU detector
and the cable-break detector, run the step state machine, and command the actuators for the
phase it is in (every tick, so the boards' watchdogs stay fed):

* REST — plan the next step: from the current base polygon, the rotation edge whose direction
  (base centroid → edge midpoint on the ground) best points at the goal; its policy comes from
  the library through symmetry, or from the onboard recompute when the library has none for the
  current failure set. Command the neutral.
* DEFORM — command the policy. No tip within `deform_settle` s after reaching it: the step failed.
* ROTATE / STRIKE — keep the command; RECOVER — command the neutral. A landing updates the
  odometry (the model's tip about the edge), is checked against the policy's landing polygon and
  logged; a chained step (the six-rod's CO often continues into OC on its own) is followed.
* A flagged broken cable or jammed actuator is recorded; later steps are recomputed for it.

The pose estimate is odometry from the model (rotation about each landing edge), tilt-corrected
by the IMU's landing detection. Everything is logged to a JSON-lines `RunLog`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.hal.interfaces import Actuators, Imu
from tensegrity_roll.onboard.autonomy.break_detector import CableBreakDetector
from tensegrity_roll.onboard.autonomy.imu_detect import DetectorConfig, TipStrikeDetector
from tensegrity_roll.onboard.autonomy.link_monitor import LinkMonitor
from tensegrity_roll.onboard.autonomy.runlog import RunLog
from tensegrity_roll.onboard.autonomy.stepper import Inputs, State, StepMachine
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose, stability
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax
from tensegrity_roll.onboard.search.recompute import CACHED, FOUND, recompute
from tensegrity_roll.policies.library import PolicyLibrary, failure_key
from tensegrity_roll.policies.policy import Policy

GROUND_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ControllerConfig:
    goal: tuple[float, float] = (3.0, 0.0)  # m, world
    goal_radius: float = 0.25  # m: close enough
    max_steps: int = 10
    deform_settle: float = 2.0  # s at the policy's lengths without a tip: the step failed
    at_target_tolerance: float = 1.5e-3  # m
    recompute_budget: float = 2.0  # s
    predict_period: float = 0.2  # s between model tension predictions
    mask_after_landing: float = 0.6  # s the break detector stays masked after a strike
    fault_give_up: float = 10.0  # s in FAULT before the run ends, reported
    jam_time: float = 0.6  # s an actuator may lag its command before it counts as jammed
    jam_gap: float = 4e-3  # m
    deform_speed: float = 0.04  # m/s of the fastest cable: every cable moves on a straight line in
    # length space and all arrive together, so the shape passes only through blends of the two
    detector: DetectorConfig = field(default_factory=DetectorConfig)


@dataclass
class StepPlan:
    step_type: str
    base: int
    axis: tuple[int, int]
    policy: Policy


class Controller:
    """See the module docstring. `start_base` is the face the robot rests on at start."""

    def __init__(self, structure: Structure, library: PolicyLibrary, actuators: Actuators, imu: Imu,
                 log: RunLog, start_base: int, config: ControllerConfig | None = None,
                 start_position: tuple[float, float] = (0.0, 0.0)) -> None:  # fmt: skip
        self.structure, self.library, self.actuators, self.imu, self.log = structure, library, actuators, imu, log
        self.config = config or ControllerConfig()
        self.machine = StepMachine()
        self.link = LinkMonitor(actuators, imu, log)
        self.broken: set[int] = set()
        self.jammed: dict[int, float] = {}
        self.base = start_base
        self.shape = relax(structure).positions[0]
        self.rotation, self.translation = pose.seat(structure, self.shape, start_base, np.eye(3),
                                                    np.array([*start_position, 0.0]), GROUND_UP)  # fmt: skip
        self.detector = TipStrikeDetector(structure, start_base, self.config.detector)
        self.detector.set_shape(self.shape)
        self.breaks = CableBreakDetector(structure.n_cables)
        self.plan: StepPlan | None = None
        self.targets = self._neutral()
        self._ramp: tuple[float, np.ndarray, np.ndarray] | None = None
        self.predicted = np.zeros(structure.n_cables)
        self._predicted_at = -np.inf
        self._at_targets_since: float | None = None
        self._last_strike = -np.inf
        self._lag_since = np.full(structure.n_cables, np.nan)
        self.failed_edges: set[tuple] = set()
        self.steps_attempted = 0
        self.steps_completed = 0
        self._landed_this_step = False
        self._fault_entries = 0
        self.landings: list[dict] = []
        self.failures: list[dict] = []
        self.recomputes = 0
        self.done: str | None = None
        self.path: list[list[float]] = [self.gcom()[:2].tolist()]

    # geometry --------------------------------------------------------------------------------
    def world(self) -> np.ndarray:
        return self.shape @ self.rotation.T + self.translation

    def gcom(self) -> np.ndarray:
        com = stability.centre_of_mass(self.structure, self.world()[None])[0]
        return com - (com @ GROUND_UP) * GROUND_UP

    def _neutral(self) -> np.ndarray:
        lengths = self.structure.d_neutral.astype(float).copy()
        for cable, value in self.jammed.items():
            lengths[cable] = value
        return lengths

    @property
    def failure(self) -> tuple:
        return failure_key(self.broken, self.jammed)

    # planning --------------------------------------------------------------------------------
    def _candidates(self) -> list[tuple[str, int]]:
        """(step type, step-table row) from the current base, best toward the goal first."""
        table = stability.step_table(self.structure)
        kind = self.structure.faces[self.base].kind
        world = self.world()
        base_centre = world[list(self.structure.faces[self.base].nodes)].mean(axis=0)
        goal = np.array([*self.config.goal, 0.0]) - self.gcom()
        goal /= max(np.linalg.norm(goal), 1e-9)
        ranked = []
        for order, step in enumerate(s for s in self.structure.step_types if s.base == kind):
            for row in table.select(step.base, step.landing):
                if table.base[row] != self.base:
                    continue
                direction = 0.5 * (world[table.a[row]] + world[table.b[row]]) - base_centre
                direction -= (direction @ GROUND_UP) * GROUND_UP
                score = float(direction @ goal / max(np.linalg.norm(direction), 1e-9))
                ranked.append((-score + 0.5 * order, step.name, int(row)))  # later step types (OO) cost more
        return [(name, row) for _, name, row in sorted(ranked)]

    def _policy_for(self, step_type: str, row: int, now: float) -> Policy | None:
        table = stability.step_table(self.structure)
        axis = (int(table.a[row]), int(table.b[row]))
        policy = self.library.find(step_type, self.base, axis, self.failure)
        if policy is not None:
            return policy
        outcome = recompute(self.structure, self.library, step_type=step_type, base=self.base, edge=axis,
                            broken=sorted(self.broken), jammed=self.jammed, budget=self.config.recompute_budget,
                            alternatives=False, start_shape=self.shape)  # fmt: skip
        self.recomputes += 1
        self.log.write(now, "recompute", status=outcome.status, step_type=step_type,
                       base=list(self.structure.faces[self.base].nodes), axis=list(axis),
                       evaluations=outcome.evaluations, seconds=outcome.seconds, reason=outcome.reason,
                       broken=sorted(self.broken), jammed=self.jammed)  # fmt: skip
        return outcome.policy if outcome.status in (FOUND, CACHED) else None

    def _plan(self, now: float) -> None:
        for step_type, row in self._candidates():
            table = stability.step_table(self.structure)
            key = (self.base, frozenset((int(table.a[row]), int(table.b[row]))), self.failure)
            if key in self.failed_edges:
                continue
            policy = self._policy_for(step_type, row, now)
            if policy is not None:
                self.plan = StepPlan(step_type, self.base, policy.axis, policy)
                return
            self.failed_edges.add(key)
        self.done = "no step possible"
        self.log.write(now, "fault", name="NO_STEP", detail="no feasible step from the current base",
                       base=list(self.structure.faces[self.base].nodes))  # fmt: skip

    # sensing ---------------------------------------------------------------------------------
    def _sense(self, now: float, lengths: np.ndarray, velocity: np.ndarray, tensions: np.ndarray) -> bool:
        """Update failure detection; True when a new failure was flagged."""
        new_failure = False
        if not self.link.healthy:  # stale or held feedback is no evidence of a jam or a break
            self._lag_since[:] = np.nan
            self.breaks.update(now, tensions, self.predicted, masked=True)
            return False
        if now - self._predicted_at >= self.config.predict_period and self.machine.state in (State.REST,
                                                                                                State.DEFORM,
                                                                                                State.RECOVER):
            result = relax(self.structure, lengths, start=self.shape, broken=sorted(self.broken),
                           settings=RelaxSettings(tol=1e-4))  # fmt: skip
            if result.converged[0]:
                self.predicted = result.tensions[0]
            self._predicted_at = now
        recently_struck = now - self._last_strike < self.config.mask_after_landing
        masked = self.machine.state in (State.ROTATE, State.STRIKE) or recently_struck
        predicted = np.where(list(self._mask_broken()), 0.0, self.predicted)
        for cable in self.breaks.update(now, tensions, predicted, masked):
            if cable not in self.broken:
                self.broken.add(cable)
                new_failure = True
                self._record_failure(now, "cable_break", cable, measured=float(tensions[cable]),
                                     predicted=float(self.predicted[cable]))  # fmt: skip
        lagging = (np.abs(self.targets - lengths) > self.config.jam_gap) & (np.abs(velocity) < 1e-3)
        lagging &= np.array([c not in self.broken and c not in self.jammed for c in range(self.structure.n_cables)])
        self._lag_since = np.where(lagging, np.where(np.isnan(self._lag_since), now, self._lag_since), np.nan)
        for cable in np.nonzero(lagging & (now - np.nan_to_num(self._lag_since, nan=now) >= self.config.jam_time))[0]:
            self.jammed[int(cable)] = float(lengths[cable])
            new_failure = True
            self._record_failure(now, "jam", int(cable), length=float(lengths[cable]))
        if new_failure:
            self._relax_neutral()
        return new_failure

    def _relax_neutral(self) -> None:
        """The model shape at the neutral under the known failures; the detector's face normals."""
        result = relax(self.structure, self._neutral(), start=self.shape, broken=sorted(self.broken))
        self.shape = pose.align_shape(result.positions[0], self.shape)  # the IMU's frame does not drift
        self.detector.set_shape(self.shape)

    def _name(self, cable: int) -> str:
        return f"{self.structure.cables[cable][0]}-{self.structure.cables[cable][1]}"

    def _mask_broken(self) -> list[bool]:
        return [c in self.broken for c in range(self.structure.n_cables)]

    def _record_failure(self, now: float, kind: str, cable: int, **detail: float) -> None:
        entry = {"kind": kind, "cable": self._name(cable), "time": now, **detail}
        self.failures.append(entry)
        self.log.write(now, "fault", name=kind.upper(), **entry)

    # landing ---------------------------------------------------------------------------------
    def _landed(self, now: float, face: int) -> None:
        previous = self.base
        table = stability.step_table(self.structure)
        shared = set(self.structure.faces[previous].nodes) & set(self.structure.faces[face].nodes)
        world = self.world()
        if len(shared) == 2 and face != previous:
            a, b = sorted(shared)
            row = table.find(previous, a, b)
            landed = stability.landing(self.structure, self.shape[None], np.array([row]))
            angle = float(landed.angle[0, 0])
            pivot, axis = pose.tip_axis(self.structure, world, row, int(landed.node[0, 0]), angle, GROUND_UP)
            turn = pose.rotation(axis, angle)
            self.rotation, self.translation = turn @ self.rotation, turn @ (self.translation - pivot) + pivot
        keep = self.world()[list(self.structure.faces[face].nodes)].mean(axis=0)
        self.base = face
        self.rotation, self.translation = pose.seat(self.structure, self.shape, face, self.rotation, keep, GROUND_UP)
        self.detector.reset_base(face)
        expected = self.plan.policy.landing if self.plan else -1
        chained = self._landed_this_step
        if not chained:
            self.steps_completed += 1
            self._landed_this_step = True
        entry = {"face": list(self.structure.faces[face].nodes), "kind": self.structure.faces[face].kind,
                 "expected": list(self.structure.faces[expected].nodes) if expected >= 0 else None,
                 "as_expected": face == expected, "chained": chained, "gcom": self.gcom()[:2].tolist()}  # fmt: skip
        entry["polygon_world"] = self.world()[list(self.structure.faces[face].nodes)][:, :2].tolist()
        self.landings.append(entry)
        self.path.append(entry["gcom"])
        self.log.write(now, "landing", step=self.steps_attempted, **entry)
        if face != expected and not chained and expected >= 0:
            self.log.write(now, "fault", name="UNEXPECTED_LANDING", detail="landed on another polygon than planned",
                           face=entry["face"], expected=entry["expected"])  # fmt: skip

    # the tick --------------------------------------------------------------------------------
    def tick(self, now: float) -> None:
        states = self.actuators.read()
        self.link.update(now)
        lengths = np.array([s.length for s in states])
        velocity = np.array([s.velocity for s in states])
        tensions = np.array([s.tension for s in states])
        if self.machine.state is State.REST:
            self._confirm_base(now)  # before the tilt is judged against a base that is not the one
        detected = self.detector.update(self.imu.samples(), now)
        if detected.strike:
            self._last_strike = now
        new_failure = self._sense(now, lengths, velocity, tensions)
        if new_failure:
            self.plan = None
        at_targets = bool(np.all((np.abs(lengths - self.targets) < self.config.at_target_tolerance)
                                 | np.array(self._mask_broken())))  # fmt: skip
        state = self.machine.state
        if state is State.REST and self.plan is None and self.done is None and not new_failure:
            if self.steps_attempted >= self.config.max_steps:
                self.done = "steps done"
            elif np.linalg.norm(self.gcom()[:2] - np.array(self.config.goal)) < self.config.goal_radius:
                self.done = "goal reached"
            elif detected.at_rest:
                self._plan(now)
        blocking = [name for name in self.actuators.faults.active if name != "ESTOP"]
        inputs = Inputs(
            estop="ESTOP" in self.actuators.faults.active,
            fault=blocking[0] if blocking and self.actuators.faults.blocks_motion else None,
            cable_failure=new_failure,
            step_requested=self.plan is not None and self.done is None,
            tipping=detected.tipping,
            strike=detected.strike,
            landed=detected.landed_face is not None,
            at_rest=detected.at_rest,
            at_targets=at_targets,
            fault_cleared=not self.actuators.faults.blocks_motion,
            estop_cleared="ESTOP" not in self.actuators.faults.active,
        )
        if detected.landed_face is not None and detected.landed_face != self.base:
            self._landed(now, detected.landed_face)
        for source, target, reason in self.machine.tick(inputs, now):
            self._enter(now, source, target, reason)
        self._deform_watch(now, at_targets)
        self._give_up_on_faults(now)
        self._command(now)

    def _enter(self, now: float, source: State, target: State, reason: str) -> None:
        self.log.write(now, "transition", **{"from": source.value, "to": target.value, "reason": reason})
        if target is State.DEFORM and self.plan is not None:
            self.steps_attempted += 1
            self._landed_this_step = False
            self._at_targets_since = None
            final = np.array(self.plan.policy.lengths)
            for cable, value in self.jammed.items():
                final[cable] = value
            self._ramp = (now, self.targets.copy(), final)
            self.targets = final
            self.log.write(now, "command", step=self.steps_attempted, step_type=self.plan.step_type,
                           base=list(self.structure.faces[self.plan.base].nodes), axis=list(self.plan.axis),
                           method=self.plan.policy.method, heuristic=self.plan.policy.heuristic,
                           actuated=len(self.plan.policy.actuated(self.structure)))  # fmt: skip
        elif target is State.RECOVER:
            if source is State.DEFORM and self.plan is not None and reason.startswith("timeout"):
                self._step_failed(now, "no tip")
            self.plan = None
            self.targets = self._neutral()
            self.log.write(now, "command", state="RECOVER", lengths="neutral")
        elif target is State.STRIKE:
            self.targets = self._neutral()  # recovery starts at the strike
        elif target is State.ESTOP:
            self.actuators.estop()
        elif target is State.FAULT:
            self._fault_entries += 1
        elif target is State.REST:
            self._relax_neutral()

    def _confirm_base(self, now: float) -> None:
        """At rest, the base is the face gravity points through; correct a missed landing."""
        face = self.detector.resting_face()
        if face is not None and face != self.base:
            self.log.write(now, "fault", name="BASE_CORRECTED", detail="gravity shows another base polygon",
                           believed=list(self.structure.faces[self.base].nodes),
                           face=list(self.structure.faces[face].nodes))  # fmt: skip
            self.base = face
            self.detector.reset_base(face)
            keep = self.world()[list(self.structure.faces[face].nodes)].mean(axis=0)
            self.rotation, self.translation = pose.seat(self.structure, self.shape, face, self.rotation, keep,
                                                        GROUND_UP)  # fmt: skip

    def _give_up_on_faults(self, now: float) -> None:
        """An e-stop ends the run; so does a fault that has not cleared within `fault_give_up`."""
        state = self.machine.state
        fatal = self.link.fatal
        if state is State.ESTOP and self.done is None:
            self.done = "e-stop"
        elif state is State.FAULT and self.done is None and fatal is not None:
            self.done = f"fault: {fatal}"
            detail = f"{fatal} does not clear: {self.actuators.faults.active[fatal]}"
            self.log.write(now, "fault", name="GAVE_UP", detail=detail)
        elif state is State.FAULT and self.done is None and (
            now - self.machine.entered >= self.config.fault_give_up or self._fault_entries > 3
        ):
            self.done = f"fault not cleared: {sorted(self.actuators.faults.active) or 'recovery timed out'}"
            self.log.write(now, "fault", name="GAVE_UP", detail=self.done)

    def _deform_watch(self, now: float, at_targets: bool) -> None:
        if self.machine.state is not State.DEFORM:
            return
        if not at_targets:
            self._at_targets_since = None
            return
        self._at_targets_since = now if self._at_targets_since is None else self._at_targets_since
        if now - self._at_targets_since >= self.config.deform_settle:
            self._step_failed(now, "no tip")
            self.machine.state, self.machine.entered = State.RECOVER, now
            self.log.write(now, "transition", **{"from": "DEFORM", "to": "RECOVER", "reason": "no tip at the policy"})
            self.plan = None
            self.targets = self._neutral()

    def _step_failed(self, now: float, why: str) -> None:
        assert self.plan is not None
        key = (self.plan.base, frozenset(self.plan.axis), self.failure)
        self.failed_edges.add(key)
        entry = {"kind": "step_failed", "why": why, "step": self.steps_attempted, "time": now,
                 "base": list(self.structure.faces[self.plan.base].nodes), "axis": list(self.plan.axis)}  # fmt: skip
        self.failures.append(entry)
        self.log.write(now, "fault", name="STEP_FAILED", **entry)

    def _command(self, now: float) -> None:
        if self.machine.state in (State.FAULT, State.ESTOP):
            self.actuators.hold()  # keeps the boards holding (and their watchdogs fed) while the link works
            return
        lengths = self.targets
        if self.machine.state is State.DEFORM and self._ramp is not None:
            start_time, start, final = self._ramp
            duration = float(np.abs(final - start).max()) / self.config.deform_speed
            fraction = 1.0 if duration <= 0 else min(1.0, (now - start_time) / duration)
            lengths = start + fraction * (final - start)
        self.actuators.command({c: float(v) for c, v in enumerate(lengths) if c not in self.broken})

    def summary(self) -> dict:
        return {
            "steps_attempted": self.steps_attempted,
            "steps_completed": self.steps_completed,
            "landings": len(self.landings),
            "failures_detected": len(self.failures),
            "failures": self.failures,
            "recomputes": self.recomputes,
            "final_position": self.gcom()[:2].tolist(),
            "distance_travelled": float(np.sum(np.linalg.norm(np.diff(np.array(self.path), axis=0), axis=1)))
            if len(self.path) > 1 else 0.0,
            "outcome": self.done or self.machine.state.value,
            "broken": [self._name(c) for c in sorted(self.broken)],
            "jammed": {self._name(c): v for c, v in self.jammed.items()},
        }
