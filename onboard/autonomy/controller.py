"""The autonomous controller: roll toward a goal, step after step, and keep going after a failure.

Each `tick(now)` (at the control rate, 50 Hz by default) runs the stages in this order, each in
its own module of this folder:

0. **link** (`link_monitor`): the HAL's fault recovery policy, every HAL fault logged when raised
   or cleared, and the faults that end a run at once;
1. **read** (`sensing`): one `Reading` of the HAL — actuator feedback, latched faults, IMU samples;
2. **failure monitor** (`failure_monitor`): broken cables and jammed actuators;
3. **detector** (`imu_detect`): tip, strike, landing, at rest; a landing moves the odometry
   (`odometry`) and is checked against the policy's landing polygon;
4. **machine tick** (`stepper`): the phase REST → DEFORM → ROTATE → STRIKE → RECOVER (+ FAULT,
   ESTOP), every change through its table, from the `Inputs` the stages above set;
5. **planner** (`planner`): at rest, the next step — request a plan, poll for the result (before
   the machine tick, which starts the step once a plan is there); with `background` (the robot)
   the search runs on a worker thread, so the loop keeps its rate while it recomputes; each plan
   taken teaches the rest the robot lies on its cost to go, each step that landed what it cost
   (`cost_to_go`: no rocking between two rests whose best steps lead to each other);
6. **command** (`command`): the phase's lengths — neutral, or a ramp to the policy — every tick,
   so the boards' watchdogs stay fed.

Return to the neutral (`release`, `ControllerConfig.release`): by default once the step is
committed — in ROTATE, the neutral shape's centre of mass beyond the rotation edge at the attitude
the detector estimates — and at the strike at the latest; or at the detected tip, at the strike,
or only once landed (`settle`) — the step's policy's own moment when its library records one
(`Policy.release`). Measured in the dynamic world: docs/results/dynamic-world.md.

The controller itself only wires the stages, applies each state's entry actions (`_enter`),
keeps the records (landings, failures, path) and logs every event to a JSON-lines `RunLog`.

Failed steps (`step_guard`): a step whose tip does not complete — no tip at the policy, a tip
that times out without a strike, a ROTATE ↔ RECOVER cycle without a new landing, or any step
back at rest on its base without a new landing (a step a new failure interrupts is replanned,
not counted) — is logged as STEP_FAILED and counted. Its edge is replanned with
a larger margin (robust onboard recompute), then given up for another edge; the same policy is
never commanded on the same base more than twice in a row. A cycle is cut (TIP_CYCLE: hold the
neutral in RECOVER, tipping ignored until REST); after `StepGuard.cycle_faults` cuts the run ends
in FAULT. After a failed step the robot first waits `rest_check` s at rest with the break and
jam detectors running before it plans again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.hal.interfaces import Actuators, Imu
from tensegrity_roll.onboard.autonomy.command import CommandConfig, Commander, with_jams
from tensegrity_roll.onboard.autonomy.cost_to_go import NO_EDGE, CostToGo, Rest
from tensegrity_roll.onboard.autonomy.failure_monitor import FailureMonitor, MonitorConfig, NewFailure
from tensegrity_roll.onboard.autonomy.imu_detect import DetectorConfig, DetectorOutput, TipStrikeDetector
from tensegrity_roll.onboard.autonomy.link_monitor import LinkMonitor
from tensegrity_roll.onboard.autonomy.odometry import Odometry
from tensegrity_roll.onboard.autonomy.planner import EdgeKey, Planner, PlanRequest, PlanResult, StepPlan, edge_key
from tensegrity_roll.onboard.autonomy.release import EdgeCrossing, moment
from tensegrity_roll.onboard.autonomy.rest_normals import RestNormals
from tensegrity_roll.onboard.autonomy.runlog import RunLog
from tensegrity_roll.onboard.autonomy.sensing import Reading, read
from tensegrity_roll.onboard.autonomy.step_guard import OTHER_EDGE, StepGuard
from tensegrity_roll.onboard.autonomy.stepper import (
    STEP_FAILED,
    STILL_ON_BASE,
    Inputs,
    State,
    StepMachine,
    StepperConfig,
)
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.physics.robust import ModelError
from tensegrity_roll.policies.library import FailureKey, PolicyLibrary, failure_key
from tensegrity_roll.policies.policy import RELEASES


@dataclass(frozen=True)
class ControllerConfig:
    goal: tuple[float, float] = (3.0, 0.0)  # m, world
    goal_radius: float = 0.25  # m: close enough
    max_steps: int = 10
    recompute_budget: float = 2.0  # s per onboard recompute
    margin: float = 0.0  # m: the onboard recompute's goal is h ≤ −margin (robust h when `robust`)
    robust: bool = True  # onboard recompute with the robust objective (onboard/physics/robust.py)
    rest_check: float = 0.6  # s at rest, detectors running, after a failed step before the next plan
    # when a step returns to the neutral (onboard/autonomy/release.py): "commit" — in ROTATE, once
    # the neutral shape's centre of mass is `release_angle` rad beyond the rotation edge — or at the
    # detected "tip", at the "strike", or once "settle"d on a new face (measured in the dynamic
    # world: docs/results/dynamic-world.md)
    release: str = "commit"
    release_angle: float = 0.0
    fault_give_up: float = 10.0  # s in FAULT before the run ends, reported
    max_fault_entries: int = 20  # FAULT entered more often than this without a landing between: the run ends
    resume_within: float = 1.0  # s: a fault that clears this soon after interrupting DEFORM resumes the step
    background: bool = False  # plan and predict on worker threads (real time); inline on a simulated clock
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    stepper: StepperConfig = field(default_factory=StepperConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    command: CommandConfig = field(default_factory=CommandConfig)


class Controller:
    """See the module docstring. `start_base` is the face the robot rests on at start."""

    def __init__(self, structure: Structure, library: PolicyLibrary, actuators: Actuators, imu: Imu,
                 log: RunLog, start_base: int, config: ControllerConfig | None = None,
                 start_position: tuple[float, float] = (0.0, 0.0)) -> None:  # fmt: skip
        self.structure, self.actuators, self.imu, self.log = structure, actuators, imu, log
        self.config = config = config or ControllerConfig()
        if config.release not in RELEASES:
            raise TensegrityError(f"controller release {config.release!r}: one of {', '.join(RELEASES)}")
        self.machine = StepMachine(timeouts=config.stepper.timeouts(), rest_wait=config.stepper.rest_wait)
        self.monitor = FailureMonitor(structure, config.monitor, config.background)
        self.link = LinkMonitor(actuators, imu, log)
        free = relax(structure)
        self.odometry = Odometry(structure, free.positions[0], start_base, start_position)
        self.detector = TipStrikeDetector(structure, start_base, config.detector)
        self.detector.set_shape(self.odometry.shape)
        # the normals of the shape resting on each face, in the body frame of the start shape (the IMU's)
        self.rest_normals = RestNormals(structure, self.odometry.shape, config.background)
        self.rest_normals.request(free, [])
        self._normals_for: FailureKey = self.failure
        self.planner = Planner(structure, library, config.goal, config.recompute_budget, config.background,
                               config.margin, ModelError() if config.robust else None)  # fmt: skip
        self.guard = StepGuard()
        self.cost_to_go = CostToGo(config.goal, config.goal_radius)  # learned at each plan taken and step landed
        self._step: StepPlan | None = None  # the step in progress (kept through RECOVER)
        self._step_from = self._here()  # the rest the step in progress left
        self._step_failed_already = False
        self._check_at_rest = False
        self._hold_until = -np.inf  # s: no plan before (the rest check after a failed step)
        self._ignore_tipping = False  # a cut cycle: tipping is ignored until REST
        self._longest_budget = 4 * config.recompute_budget  # s: the longer search before "no step"
        self.commander = Commander(self._neutral(), config.command)
        self.plan: StepPlan | None = None
        self.failed_edges: set[EdgeKey] = set()
        self._last_strike = -np.inf
        self._landed_this_step = False
        self._fault_entries = 0
        self._fault_from: State | None = None  # the state FAULT was entered from
        self._lengths = np.array(structure.d_neutral, dtype=float)  # m, measured at the last tick
        self._crossing: EdgeCrossing | None = None  # the step's rotation edge, in ROTATE
        self._released = True  # the step's command is back at the neutral
        self.steps_attempted = 0
        self.steps_completed = 0
        self.landings: list[dict] = []
        self.failures: list[dict] = []
        self.recomputes = 0
        self.done: str | None = None
        self.path: list[list[float]] = [self.odometry.gcom()[:2].tolist()]

    @property
    def base(self) -> int:
        """The face the robot rests on (odometry's belief)."""
        return self.odometry.base

    @property
    def broken(self) -> set[int]:
        return self.monitor.broken

    @property
    def jammed(self) -> dict[int, float]:
        return self.monitor.jammed

    @property
    def failure(self) -> FailureKey:
        return failure_key(self.broken, self.jammed)

    def _neutral(self) -> np.ndarray:
        return with_jams(self.structure.d_neutral, self.jammed)

    def _face(self, face: int) -> list[int]:
        return list(self.structure.faces[face].nodes)

    def _name(self, cable: int) -> str:
        return f"{self.structure.cables[cable][0]}-{self.structure.cables[cable][1]}"

    # the tick --------------------------------------------------------------------------------
    def tick(self, now: float) -> None:
        """One control cycle at time `now` (s, the HAL's clock); see the module docstring."""
        self.link.update(now)  # the HAL's recovery policy, its faults logged
        reading = read(self.actuators, self.imu)
        self._lengths = reading.lengths
        rest = self.rest_normals.take()
        if rest is not None:
            self.detector.set_rest(rest)
        if self.machine.state is State.REST:
            self._confirm_base(now)  # before the tilt is judged against a base that is not the one
        detected = self.detector.update(reading.imu, now)
        if detected.strike:
            self._last_strike = now
        new_failure = self._monitor(now, reading, detected.at_rest)
        at_targets = self.commander.at_targets(reading.lengths, self.monitor.broken_mask())
        if detected.landed_face is not None and detected.landed_face != self.base:
            self._landed(now, detected.landed_face)  # before planning: a roll at rest voids the old base's plan
        if self.machine.state is State.REST and self.plan is None and self.done is None and not new_failure:
            self._rest(now, detected)
        inputs = self._inputs(now, reading, detected, new_failure, at_targets)
        for source, target, reason in self.machine.tick(inputs, now):
            self._enter(now, source, target, reason)
        if self.machine.state is State.ROTATE:
            self._release_in_rotate(now)
        self._give_up_on_faults(now)
        self.commander.send(now, self.machine.state, self.actuators, self.broken)

    def _inputs(self, now: float, reading: Reading, detected: DetectorOutput, new_failure: bool,
                at_targets: bool) -> Inputs:  # fmt: skip
        return Inputs(
            estop=reading.estop,
            fault=reading.fault,
            cable_failure=new_failure,
            step_requested=self.plan is not None and self.done is None,
            # tipping is judged once the resting normals of the shape the robot has now are there
            tipping=detected.tipping and not self._ignore_tipping and not self.rest_normals.pending,
            strike=detected.strike,
            landed=detected.landed_face is not None,
            at_rest=detected.at_rest,
            at_targets=at_targets,
            settled=self.commander.settled(now, self.machine.state, at_targets),
            fault_cleared=not reading.blocks_motion,
            resume=self._resumable(now),
            estop_cleared=not reading.estop,
        )

    # failure monitor -------------------------------------------------------------------------
    def _monitor(self, now: float, reading: Reading, at_rest: bool) -> bool:
        """Run the failure monitor; True when a new failure was flagged (the plan is then void)."""
        new = self.monitor.update(now, reading, self.machine.state, self.commander.targets, self.odometry.shape,
                                  self._last_strike, self.base, at_rest)  # fmt: skip
        for failure in new:
            self._record_failure(now, failure)
        if new:
            self._relax_neutral()
            self.plan = None
            self.planner.cancel()
        return bool(new)

    def _record_failure(self, now: float, failure: NewFailure) -> None:
        entry = {"kind": failure.kind, "cable": self._name(failure.cable), "time": now, **failure.detail}
        self.failures.append(entry)
        self.log.write(now, "fault", name=failure.kind.upper(), **entry)

    def _relax_neutral(self) -> None:
        """The model shape at the neutral under the known failures; the detector's face normals,
        gravity-free and (once computed) resting under the weight, redone when the failures change."""
        result = relax(self.structure, self._neutral(), start=self.odometry.shape, broken=sorted(self.broken))
        self.odometry.set_shape(result.positions[0])  # the IMU's frame does not drift
        if self.failure != self._normals_for:
            self._normals_for = self.failure
            self.detector.set_shape(self.odometry.shape)
            self.rest_normals.request(result, sorted(self.broken))

    # planner ---------------------------------------------------------------------------------
    def _rest(self, now: float, detected: DetectorOutput) -> None:
        """At rest without a plan: end the run, or ask the planner and take its answer."""
        if self.steps_attempted >= self.config.max_steps:
            self.done = "steps done"
        elif np.linalg.norm(self.odometry.gcom()[:2] - np.array(self.config.goal)) < self.config.goal_radius:
            self.done = "goal reached"
        elif detected.at_rest and now >= self._hold_until and not self.planner.pending:
            self.planner.request(self._plan_request())  # the snapshot only when the planner takes it
        result = self.planner.poll()
        if result is not None:
            self._take_plan(now, result)

    def _plan_request(self) -> PlanRequest:
        return PlanRequest(base=self.base, world=self.odometry.world(), gcom=self.odometry.gcom(),
                           shape=self.odometry.shape.copy(), broken=frozenset(self.broken),
                           jammed=tuple(sorted(self.jammed.items())), skip=frozenset(self.failed_edges),
                           margins=tuple(self.guard.margins.items()), blocked=self.guard.blocked(),
                           steps=self._steps_out(), cost_to_go=self.cost_to_go, rests=self._rests())  # fmt: skip

    def _rests(self) -> tuple[frozenset[int], ...]:
        """Per face, the faces that are one rest with it (the detector's view: each alone until the
        robot is seen to sag)."""
        return tuple(frozenset(self.detector.rest_faces(face)) for face in range(len(self.structure.faces)))

    def _steps_out(self) -> tuple[tuple[int, int, int], ...] | None:
        """(face, a, b): the rotation edges out of the support polygon the robot rests on (the rest
        model's, once the IMU shows the robot sagging on it; None before: the base's own edges)."""
        rest = self.detector.rest
        if rest is None or not self.detector.sags:
            return None
        return tuple((face, *sorted(edge)) for face, edge in rest.steps_from(self.structure, self.base))

    def _take_plan(self, now: float, result: PlanResult) -> None:
        for record in result.recomputes:
            outcome = record.outcome
            self.recomputes += 1
            self.log.write(now, "recompute", status=outcome.label, ok=outcome.ok, step_type=record.step_type,
                           base=self._face(record.base), axis=list(record.axis), evaluations=outcome.evaluations,
                           heuristic=outcome.policy.heuristic if outcome.policy else None,
                           robust_heuristic=outcome.policy.robust_heuristic if outcome.policy else None,
                           seconds=outcome.seconds, reason=outcome.reason, broken=sorted(self.broken),
                           jammed=self.jammed)  # fmt: skip
        self.plan = result.plan
        if result.value is not None:  # the rest the robot lies on costs at least its best step's value
            self._learn(self._here(), result.value)
        if result.plan is None and not result.proven and self.planner.recompute_budget < self._longest_budget:
            self.planner.recompute_budget *= 4  # not proven: search again, longer, before giving up
            self.log.write(now, "replan", detail="no step found within the budget: searching longer",
                           budget=self.planner.recompute_budget, base=self._face(self.base))  # fmt: skip
            return
        self.planner.recompute_budget = self.config.recompute_budget
        self.failed_edges.update(result.infeasible)
        if result.plan is None:
            self.done = "no step possible" if result.proven else "no step found within the budget"
            self.log.write(now, "fault", name="NO_STEP", detail=f"{self.done} from the current base",
                           base=self._face(self.base))  # fmt: skip

    # detector: landings and the base ---------------------------------------------------------
    def _landed(self, now: float, face: int) -> None:
        """The detector saw the robot land on `face`: move the odometry, record the landing. A roll
        in REST (no step in progress) is an unplanned landing, no step made."""
        at_rest = self.machine.state is State.REST
        step = None if at_rest else self._step or self.plan
        began = self._step  # a step commanded (not a plan taken just before an unplanned tip)
        if began is not None and began.base != self.base and self.detector.same_rest(began.base, self.base):
            self.odometry.seat(began.base)  # the step left the rest from the face holding its edge: tip from there
        self.odometry.land(face, self.detector.rolled)
        self.detector.reset_base(face)
        self.guard.landed_elsewhere()
        self._drop_plan_at_rest()
        expected = step.policy.landing if step else -1
        chained = self._landed_this_step or at_rest
        if not chained:
            self.steps_completed += 1
            self._landed_this_step = True
            self._fault_entries = 0  # a step made: the link works
        gcom = self.odometry.gcom()[:2].tolist()
        entry = {"time": now, "face": self._face(face), "kind": self.structure.faces[face].kind,
                 "expected": self._face(expected) if expected >= 0 else None,
                 "as_expected": expected >= 0 and self.detector.same_rest(expected, face), "chained": chained,
                 "gcom": gcom,
                 "polygon_world": self.odometry.face_world(face)[:, :2].tolist()}  # fmt: skip
        self.landings.append(entry)
        self.path.append(gcom)
        self.log.write(now, "landing", step=self.steps_attempted, **entry)
        if not entry["as_expected"] and not chained and expected >= 0:
            self.log.write(now, "fault", name="UNEXPECTED_LANDING", detail="landed on another polygon than planned",
                           face=entry["face"], expected=entry["expected"])  # fmt: skip

    def _confirm_base(self, now: float) -> None:
        """At rest, the base is the face gravity points through; correct a missed landing."""
        face = self.detector.resting_face()
        if face is not None and face != self.base:
            self.log.write(now, "fault", name="BASE_CORRECTED", detail="gravity shows another base polygon",
                           believed=self._face(self.base), face=self._face(face))  # fmt: skip
            self.detector.reset_base(face)
            self.odometry.seat(face)
            self._drop_plan_at_rest()

    def _drop_plan_at_rest(self) -> None:
        """In REST the base changed (a slow roll, a corrected base): a plan made or being made from
        the old base is void; the next plan starts from the new one."""
        if self.machine.state is State.REST:
            self.plan = None
            self.planner.cancel()

    # machine: entry actions ------------------------------------------------------------------
    def _enter(self, now: float, source: State, target: State, reason: str) -> None:
        self.log.write(now, "transition", **{"from": source.value, "to": target.value, "reason": reason})
        if target is State.DEFORM and source is State.FAULT:
            self.commander.resume(now, self._lengths)
        elif target is State.DEFORM and self.plan is not None:
            self._begin_step(now, self.plan)
        elif target is State.ROTATE and source is State.RECOVER and self.guard.tipped_again():
            self._cut_cycle(now)
        elif target is State.RECOVER:
            if source is State.DEFORM and reason in STEP_FAILED:
                self._step_failed(now, "no tip")
            elif reason == "cable failure":
                self._step = None  # interrupted by a failure, not failed: replanned for it
            elif source in (State.ROTATE, State.STRIKE) and (reason.startswith("timeout") or reason == STILL_ON_BASE) \
                    and not self._landed_this_step:
                self._step_failed(now, f"the tip did not complete ({reason})")
            self.plan = None
            self._released = True
            self.commander.hold(self._neutral())
            self.log.write(now, "command", state="RECOVER", lengths="neutral")
        elif target is State.ROTATE and source is State.DEFORM and self._step is not None:
            self._released = False
            self._crossing = EdgeCrossing(self.structure, self.odometry.shape, self._step.axis,
                                          self._step.policy.landing)  # fmt: skip
            self._release_in_rotate(now)
        elif target is State.STRIKE and self._release_moment() != "settle":
            self._release(now, "strike")  # recovery starts at the strike at the latest
        elif target is State.ESTOP:
            self.actuators.estop()
        elif target is State.FAULT:
            self._fault_entries += 1
            self._fault_from = source
        elif target is State.REST:
            if self._step is not None and not self._landed_this_step:  # the step guard's: replanned, given up
                self._step_failed(now, "back at rest on its base without a new landing")
            elif self._step is not None:  # what the step cost: its own plus the cost to go from where it ended
                cost = self._step.cost + self.cost_to_go.estimate(self._here())
                self._learn(self._step_from, cost, frozenset(self._step.axis))
            self._step = None
            self._relax_neutral()
            self.detector.set_step_shape(None)
            self._ignore_tipping = False
            if self._check_at_rest:  # the break and jam detectors look at the robot lying still first
                self._check_at_rest = False
                self._hold_until = now + self.config.rest_check
                self.log.write(now, "rest_check", seconds=self.config.rest_check)

    def _release_in_rotate(self, now: float) -> None:
        """In ROTATE: back to the neutral at the tip, or once the step is committed (`release`)."""
        if self._released or self._crossing is None:
            return
        moment = self._release_moment()
        if moment == "tip":
            self._release(now, "tip")
        elif moment == "commit" and self._crossing.committed(self.detector.down, self.config.release_angle):
            self._release(now, "committed: the neutral's centre of mass is beyond the edge")

    def _release_moment(self) -> str:
        """The step's release moment: its policy's own (`Policy.release`, measured in the dynamic
        world), else `ControllerConfig.release`."""
        return moment(self._step.policy if self._step is not None else None, self.config.release)

    def _release(self, now: float, reason: str) -> None:
        if not self._released:
            self._released = True
            self.commander.hold(self._neutral())
            self.log.write(now, "command", state=self.machine.state.value, lengths="neutral", reason=reason)

    def _cut_cycle(self, now: float) -> None:
        """A ROTATE ↔ RECOVER cycle without a new landing: the step failed; hold the neutral in
        RECOVER with tipping ignored until REST, or end in FAULT after too many cycles."""
        self.log.write(now, "fault", name="TIP_CYCLE", detail="tipping again without a new landing",
                       base=self._face(self.base), cycles_cut=self.guard.cycles_cut)  # fmt: skip
        self._step_failed(now, "tip cycle")
        self._ignore_tipping = True
        self.commander.hold(self._neutral())
        if self.guard.give_up:
            self.machine.state, self.machine.entered = State.FAULT, now
            self.done = f"tip cycles: {self.guard.cycles_cut} cut without a new landing"
            self.log.write(now, "fault", name="GAVE_UP", detail=self.done)
        else:
            self.machine.state, self.machine.entered = State.RECOVER, now
        self.log.write(now, "transition", **{"from": "ROTATE", "to": self.machine.state.value,
                                              "reason": "tip cycle cut"})  # fmt: skip

    def _here(self) -> Rest:
        """The rest the robot lies on: its faces, and where on the ground (m)."""
        return Rest(frozenset(self.detector.rest_faces(self.base)), self.odometry.gcom()[:2].copy())

    def _learn(self, rest: Rest, value: float, edge: frozenset[int] = NO_EDGE) -> None:
        """The rest — or its step over `edge` — costs at least `value` m (`cost_to_go`)."""
        self.cost_to_go = self.cost_to_go.learn(rest, value, edge)

    def _begin_step(self, now: float, plan: StepPlan) -> None:
        self.steps_attempted += 1
        self._step_from = self._here()
        self._landed_this_step = False
        self._step, self._step_failed_already = plan, False
        self.guard.commanded(plan.base, plan.policy.lengths)
        self.detector.set_step_shape(plan.shape)  # computed by the planner, off the tick
        self.commander.begin_step(now, with_jams(plan.policy.lengths, self.jammed))
        self.log.write(now, "command", step=self.steps_attempted, step_type=plan.step_type, base=self._face(plan.base),
                       axis=list(plan.axis), method=plan.policy.method, heuristic=plan.policy.heuristic,
                       robust_heuristic=plan.policy.robust_heuristic,
                       actuated=len(plan.policy.actuated(self.structure)))  # fmt: skip

    def _step_failed(self, now: float, why: str) -> None:
        """Count the step in progress as failed (once), mark its edge, check at rest before replanning."""
        step = self._step
        if step is None or self._step_failed_already:
            return
        self._step_failed_already = True
        key = edge_key(step.base, step.axis, self.failure)
        policy = step.policy  # the margin it kept (robust h when the recompute is robust): the replan keeps more
        robust = policy.robust_heuristic if self.config.robust and policy.robust_heuristic is not None else None
        kept = -(policy.heuristic if robust is None else robust)
        then = self.guard.failed(key, max(self.guard.margin_for(key), self.config.margin, kept))
        if then == OTHER_EDGE:
            self.failed_edges.add(key)
        self._check_at_rest = True
        entry = {"kind": "step_failed", "why": why, "step": self.steps_attempted, "time": now,
                 "base": self._face(step.base), "axis": list(step.axis), "next": then,
                 "margin": self.guard.margin_for(key)}  # fmt: skip
        self.failures.append(entry)
        self.log.write(now, "fault", name="STEP_FAILED", **entry)

    def _resumable(self, now: float) -> bool:
        """In FAULT: a stall that interrupted DEFORM and cleared within `resume_within` s — the
        boards held the shape, so the step goes on from where they held it."""
        return (self.machine.state is State.FAULT and self._fault_from is State.DEFORM and self.plan is not None
                and now - self.machine.entered <= self.config.resume_within)  # fmt: skip

    def _give_up_on_faults(self, now: float) -> None:
        """An e-stop ends the run; so does a fault that never clears (at once), one that has not
        cleared within `fault_give_up`, or FAULT entered too often without a landing between."""
        state, config = self.machine.state, self.config
        fatal = self.link.fatal
        if state is State.ESTOP and self.done is None:
            self.done = "e-stop"
        elif state is State.FAULT and self.done is None and fatal is not None:
            self.done = f"fault: {fatal}"
            self.log.write(now, "fault", name="GAVE_UP", detail=f"{fatal}: {self.actuators.faults.active[fatal]}")
        elif state is State.FAULT and self.done is None and (
            now - self.machine.entered >= config.fault_give_up or self._fault_entries > config.max_fault_entries
        ):
            self.done = f"fault not cleared: {', '.join(sorted(self.actuators.faults.active)) or 'recovery timed out'}"
            self.log.write(now, "fault", name="GAVE_UP", detail=self.done)

    # records ---------------------------------------------------------------------------------
    def summary(self) -> dict:
        travelled = np.linalg.norm(np.diff(np.array(self.path), axis=0), axis=1) if len(self.path) > 1 else [0.0]
        return {
            "steps_attempted": self.steps_attempted,
            "steps_completed": self.steps_completed,
            "landings": len(self.landings),
            "failures_detected": len(self.failures),
            "failed_steps": self.guard.failed_steps,
            "unplanned_landings": sum(not entry["as_expected"] for entry in self.landings),
            "tip_cycles_cut": self.guard.cycles_cut,
            "failures": self.failures,
            "recomputes": self.recomputes,
            "final_position": self.odometry.gcom()[:2].tolist(),
            "distance_travelled": float(np.sum(travelled)),
            "outcome": self.done or self.machine.state.value,
            "broken": [self._name(c) for c in sorted(self.broken)],
            "jammed": {self._name(c): v for c, v in self.jammed.items()},
            "holds_in_fault": self.commander.holds_in_fault,
        }

    def close(self) -> None:
        """Stop the worker threads (a search or prediction still running finishes unseen)."""
        self.planner.close()
        self.monitor.close()
        self.rest_normals.close()
