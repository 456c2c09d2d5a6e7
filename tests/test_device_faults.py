"""Device failures as named faults (never exceptions), the activation sequence and the recovery
policy, in one process on the simulated clock (the separate-process runs: test_robot_path.py)."""

from __future__ import annotations

import contextlib
import os
import uuid

import pytest
from tensegrity_roll.hal.backends.can_backend import CanActuators
from tensegrity_roll.hal.emulators.devices import CanBoardsEmulator
from tensegrity_roll.hal.interfaces import RECOVERY_QUIET, HalError
from tensegrity_roll.hal.rig import make_rig
from tensegrity_roll.hal.safety import Fault
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
from tensegrity_roll.onboard.autonomy.controller import Controller, ControllerConfig
from tensegrity_roll.onboard.autonomy.runlog import RunLog, read_log
from tensegrity_roll.onboard.autonomy.stepper import State
from tensegrity_roll.policies.library import load_shipped_library


def cycle(rig, command=None):
    if command is not None:
        rig.actuators.command(command)
    rig.actuators.read()
    rig.advance(0.02)


def test_a_pty_that_goes_away_is_link_lost_not_a_traceback(six_rod):
    rig = make_rig("serial-pty", SimulatedRobot(six_rod))
    try:
        os.close(rig._fds.pop(0))  # the board's end of its pty: the device is gone
        rig.actuators.read()
        active = rig.actuators.faults.active
        assert Fault.LINK_LOST in active and "Input/output error" in active[Fault.LINK_LOST]
        rig.actuators.hold()  # nothing raised on a dead link
        assert rig.actuators.command(six_rod.d_neutral).refused
    finally:
        rig.close()


def test_a_board_that_stops_reading_is_write_blocked_and_clears_when_it_reads_again(twelve_rod):
    rig = make_rig("serial-pty", SimulatedRobot(twelve_rod))
    try:
        rig.devices[0].reading = False
        for _ in range(5000):  # the pty's queue fills; a write never blocks the loop
            rig.actuators.hold()
            if Fault.WRITE_BLOCKED in rig.actuators.faults.active:
                break
        assert Fault.WRITE_BLOCKED in rig.actuators.faults.active and rig.actuators.link.blocked >= 1
        rig.devices[0].reading = True
        for _ in range(round(3 * RECOVERY_QUIET / 0.02)):
            rig.actuators.recover()
            cycle(rig)
        assert Fault.WRITE_BLOCKED not in rig.actuators.faults.active
    finally:
        rig.close()


def can_pair(robot):
    channel = f"faults-{uuid.uuid4().hex[:8]}"
    emulator = CanBoardsEmulator(robot, channel)
    structure = robot.structure
    actuators = CanActuators(structure.d_min, structure.d_max, channel=channel, clock=lambda: robot.time)
    actuators.configure()

    def advance(dt):
        emulator.service()
        robot.advance(dt)
        emulator.publish()

    return emulator, actuators, advance


def test_activation_clears_a_latched_watchdog_and_answers_a_board_that_waits_for_setpoints(six_rod):
    robot = SimulatedRobot(six_rod)
    emulator, actuators, advance = can_pair(robot)
    try:
        for board in emulator.boards.values():
            board.errors |= cp.ERRORS["WATCHDOG"]  # left latched by an earlier host
        actuators.activate(wait=advance)
        assert not any(board.errors & cp.ERRORS["WATCHDOG"] for board in emulator.boards.values())
        changes = [(r.name, r.event) for r in actuators.faults.log]
        assert ("WATCHDOG", "raised") in changes and ("WATCHDOG", "cleared") in changes
        assert not actuators.faults.blocks_motion
        target = six_rod.d_neutral.copy()
        target[0] -= 0.01
        for _ in range(30):
            actuators.command(target)
            actuators.read()
            advance(0.02)
        assert robot.lengths[0] == pytest.approx(target[0], abs=1e-4)  # tracking
    finally:
        actuators.shutdown()
        emulator.close()


def test_activation_refuses_an_estopped_board(six_rod):
    robot = SimulatedRobot(six_rod)
    emulator, actuators, advance = can_pair(robot)
    try:
        emulator.boards[2].estop()
        with pytest.raises(HalError, match=r"board 2 .*ESTOP latched"):
            actuators.activate(wait=advance)
    finally:
        actuators.shutdown()
        emulator.close()


@pytest.mark.parametrize("kind", ["can-virtual", "serial-pty"])
def test_a_stall_clears_by_the_policy_then_the_watchdog(kind, six_rod):
    rig = make_rig(kind, SimulatedRobot(six_rod))
    try:
        for _ in range(5):
            cycle(rig, six_rod.d_neutral)
        rig.devices[0].silent = True
        for _ in range(25):  # 0.5 s without a word from the board; the host sends nothing either
            rig.actuators.read()
            rig.advance(0.02)
        assert {Fault.STALE_FEEDBACK, Fault.HEARTBEAT_LOST} <= set(rig.actuators.faults.active)
        assert rig.actuators.recover() == []  # the condition lasts: nothing clears
        rig.devices[0].silent = False
        for _ in range(round(4 * RECOVERY_QUIET / 0.02)):
            rig.actuators.recover()
            cycle(rig, six_rod.d_neutral)
        assert not rig.actuators.faults.active, rig.actuators.faults.active  # the board's WATCHDOG too
        order = [r.name for r in rig.actuators.faults.log if r.event == "cleared"]
        assert order.index("WATCHDOG") > order.index("STALE_FEEDBACK")  # the link first, then the board
        target = six_rod.d_neutral.copy()
        target[1] -= 0.01
        for _ in range(30):
            cycle(rig, target)
        assert rig.robot.lengths[1] == pytest.approx(target[1], abs=1e-4)  # tracking again
    finally:
        rig.close()


def test_the_controller_holds_through_a_stall_without_false_jams_and_goes_on(tmp_path, six_rod):
    robot = SimulatedRobot(six_rod)
    rig = make_rig("can-virtual", robot)
    log = RunLog(tmp_path / "log.jsonl")
    controller = Controller(six_rod, load_shipped_library(six_rod), rig.actuators, rig.imu, log, robot.base,
                            ControllerConfig(max_steps=3))  # fmt: skip
    stalled_at = None
    try:
        while controller.done is None and robot.time < 120:
            if stalled_at is None and controller.machine.state is State.DEFORM and controller.steps_attempted == 2:
                stalled_at = robot.time
                rig.devices[0].silent = True  # the boards freeze mid-step for 1 s
            if stalled_at is not None and robot.time - stalled_at >= 1.0:
                rig.devices[0].silent = False
            rig.advance(0.02)
            controller.tick(robot.time)
    finally:
        rig.close()
        log.close()
    events = read_log(tmp_path / "log.jsonl")
    stale = [e for e in events if e["event"] == "fault" and e["name"] == "STALE_FEEDBACK" and e["change"] == "raised"]
    assert stalled_at is not None and stale and stale[0]["at"] - stalled_at <= 0.06 + 0.02 + 1e-9  # within a tick
    assert any(e["event"] == "transition" and e["to"] == "FAULT" for e in events)
    assert controller.commander.holds_in_fault > 0
    assert not [f for f in controller.failures if f["kind"] in ("jam", "cable_break")]
    assert controller.done == "steps done" and controller.steps_completed >= 2


def test_a_fault_that_does_not_clear_ends_the_run_naming_its_faults_in_words(tmp_path, six_rod):
    robot = SimulatedRobot(six_rod)
    rig = make_rig("can-virtual", robot)
    rig.devices[0].silent = True  # the boards never answer again
    with contextlib.closing(RunLog(tmp_path / "log.jsonl")) as log:
        controller = Controller(six_rod, load_shipped_library(six_rod), rig.actuators, rig.imu, log, robot.base,
                                ControllerConfig(max_steps=3, fault_give_up=0.5))  # fmt: skip
        with contextlib.closing(rig):
            while controller.done is None and robot.time < 30:
                rig.advance(0.02)
                controller.tick(robot.time)
    names = sorted(rig.actuators.faults.active)
    assert names and controller.done == f"fault not cleared: {', '.join(names)}"  # NAME, NAME: no list repr
