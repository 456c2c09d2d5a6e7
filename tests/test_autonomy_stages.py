"""The controller's stages on their own: stepper config, fault names, planner seam, a failed step."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tensegrity_roll.hal.rig import make_rig
from tensegrity_roll.hal.safety import MOTION_BLOCKING, Fault
from tensegrity_roll.hal.wire.can_protocol import ERRORS
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
from tensegrity_roll.onboard.autonomy.command import CommandConfig
from tensegrity_roll.onboard.autonomy.controller import Controller, ControllerConfig
from tensegrity_roll.onboard.autonomy.odometry import Odometry
from tensegrity_roll.onboard.autonomy.planner import Planner, PlanRequest
from tensegrity_roll.onboard.autonomy.runlog import RunLog, read_log
from tensegrity_roll.onboard.autonomy.stepper import NO_TIP, STILL_ON_BASE, Inputs, State, StepMachine, StepperConfig
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.policies.library import PolicyLibrary, load_shipped_library


def test_every_fault_name_is_a_member_that_equals_its_string():
    assert set(ERRORS) <= {f.value for f in Fault} and set(Fault) >= MOTION_BLOCKING
    for fault in Fault:
        assert fault == fault.value and hash(fault) == hash(fault.value) and f"{fault}" == fault.value


def test_settled_in_deform_goes_through_the_table():
    machine = StepMachine(state=State.DEFORM, entered=0.0)
    (source, target, reason), = machine.tick(Inputs(settled=True), 0.5)
    assert (source, target, reason) == (State.DEFORM, State.RECOVER, NO_TIP)
    machine = StepMachine(state=State.DEFORM, entered=0.0)
    assert machine.tick(Inputs(settled=True, tipping=True), 0.5)[0][1] is State.ROTATE  # a tip wins


def test_a_slow_roll_in_deform_and_a_tip_that_did_not_happen_in_rotate_end_the_state():
    """Issue 13: a landing the tip thresholds never saw ends DEFORM (not "no tip"); a robot back at
    rest on its base in ROTATE, the tipping flag cleared, recovers at once (not after the 4 s timeout)."""
    machine = StepMachine(state=State.DEFORM, entered=0.0)
    assert machine.tick(Inputs(landed=True, settled=True), 0.5) == [
        (State.DEFORM, State.RECOVER, "landed without a detected tip")]
    machine = StepMachine(state=State.ROTATE, entered=0.0)
    assert machine.tick(Inputs(at_rest=True, tipping=True), 0.5) == []
    assert machine.tick(Inputs(at_rest=True), 0.52) == [(State.ROTATE, State.RECOVER, STILL_ON_BASE)]


def test_stepper_timeouts_come_from_the_config():
    config = StepperConfig.from_dict({"rotate": 1.5})
    machine = StepMachine(state=State.ROTATE, entered=0.0, timeouts=config.timeouts())
    still = Inputs(at_rest=True, tipping=True)  # lying still off its base, the tip not yet judged
    assert machine.tick(still, 1.4) == [] and machine.tick(still, 1.6)[0][1] is State.RECOVER
    for bad, words in [({"spin": 1}, "unknown key 'spin'"), ({"deform": -1}, "deform must be a positive"),
                       ([3], "expected a mapping")]:
        with pytest.raises(TensegrityError, match=words):
            StepperConfig.from_dict(bad)


def test_the_planner_answers_once_per_request_and_forgets_on_cancel(six_rod):
    robot = SimulatedRobot(six_rod)
    odometry = Odometry(six_rod, robot.shape, robot.base, (0.0, 0.0))
    planner = Planner(six_rod, load_shipped_library(six_rod), (3.0, 0.0), 2.0)
    request = PlanRequest(robot.base, odometry.world(), odometry.gcom(), odometry.shape, frozenset(), (), frozenset())
    assert planner.poll() is None
    planner.request(request)
    result = planner.poll()
    assert result.plan is not None and result.plan.base == robot.base and not result.recomputes
    assert planner.poll() is None
    planner.request(request)
    planner.cancel()
    assert planner.poll() is None
    first = planner.candidates(request)[0]
    skipped = dataclasses.replace(request, skip=frozenset({(robot.base, frozenset(result.plan.axis), request.failure)}))
    assert planner.plan(skipped).plan.axis != result.plan.axis and first[0] == result.plan.step_type


def test_a_policy_that_does_not_tip_fails_the_step_through_the_machine(tmp_path, six_rod):
    shipped = load_shipped_library(six_rod)
    neutral = tuple(float(v) for v in six_rod.d_neutral)
    library = PolicyLibrary(six_rod, [dataclasses.replace(p, lengths=neutral) for p in shipped.policies])
    robot = SimulatedRobot(six_rod)
    rig = make_rig("sim", robot)
    log = RunLog(tmp_path / "log.jsonl", sync=False)
    config = ControllerConfig(max_steps=2, command=CommandConfig(deform_settle=0.4))
    controller = Controller(six_rod, library, rig.actuators, rig.imu, log, robot.base, config)
    try:
        while controller.done is None and robot.time < 30:
            rig.advance(0.02)
            controller.tick(robot.time)
    finally:
        rig.close()
        log.close()
    events = read_log(tmp_path / "log.jsonl")
    no_tip = [e for e in events if e["event"] == "transition" and e["reason"] == NO_TIP]
    failed = [e for e in events if e["event"] == "fault" and e["name"] == "STEP_FAILED"]
    assert no_tip and len(failed) == len(no_tip) and failed[0]["next"] == "replan with a larger margin"
    # the failed edge is replanned by the onboard recompute with a larger margin, not retried as it was
    commands = [e for e in events if e["event"] == "command" and "step" in e]
    assert commands[1]["method"] == "recompute" and set(commands[1]["axis"]) == set(failed[0]["axis"])
    assert controller.steps_completed == 1 and robot.landings == 1
    assert np.allclose(robot.lengths, six_rod.d_neutral, atol=2e-3)
