"""State machine, IMU detection, break detection, controller and bench runs."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tensegrity_roll.hal.interfaces import ImuSample
from tensegrity_roll.hal.world.quasi_static import SimConfig, SimulatedRobot
from tensegrity_roll.onboard.app.bench import run_bench
from tensegrity_roll.onboard.app.scene import load_scene
from tensegrity_roll.onboard.autonomy.break_detector import CableBreakDetector
from tensegrity_roll.onboard.autonomy.imu_detect import GRAVITY, TipStrikeDetector
from tensegrity_roll.onboard.autonomy.runlog import read_log
from tensegrity_roll.onboard.autonomy.stepper import TIMEOUTS, Inputs, State, StepMachine
from tensegrity_roll.onboard.physics import pose, stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import load_shipped_library

CLI = [sys.executable, "-m", "tensegrity_roll.onboard"]
ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    "start, inputs, end",
    [
        (State.REST, Inputs(step_requested=True), State.DEFORM),
        (State.REST, Inputs(tipping=True), State.ROTATE),
        (State.DEFORM, Inputs(tipping=True), State.ROTATE),
        (State.DEFORM, Inputs(strike=True), State.STRIKE),
        (State.ROTATE, Inputs(strike=True), State.STRIKE),
        (State.ROTATE, Inputs(landed=True), State.RECOVER),
        (State.STRIKE, Inputs(landed=True), State.RECOVER),
        (State.RECOVER, Inputs(tipping=True), State.ROTATE),
        (State.RECOVER, Inputs(at_targets=True, at_rest=True), State.REST),
        (State.RECOVER, Inputs(at_targets=True), State.RECOVER),
        (State.FAULT, Inputs(fault_cleared=True), State.RECOVER),
        (State.ESTOP, Inputs(estop_cleared=True), State.FAULT),
        (State.DEFORM, Inputs(cable_failure=True), State.RECOVER),
        (State.ROTATE, Inputs(cable_failure=True), State.ROTATE),  # deferred while tipping
        (State.DEFORM, Inputs(fault="WATCHDOG"), State.FAULT),
        (State.DEFORM, Inputs(estop=True, fault="WATCHDOG", cable_failure=True), State.ESTOP),  # order
        (State.REST, Inputs(fault="BUS_OFF", cable_failure=True), State.FAULT),
        (State.ESTOP, Inputs(fault="BUS_OFF", estop=True), State.ESTOP),
    ],
)
def test_transitions(start, inputs, end):
    machine = StepMachine(state=start, entered=0.0)
    machine.tick(inputs, 0.1)
    assert machine.state is end


@pytest.mark.parametrize("state, target", [(State.DEFORM, State.RECOVER), (State.ROTATE, State.RECOVER),
                                           (State.STRIKE, State.RECOVER), (State.RECOVER, State.FAULT)])  # fmt: skip
def test_timeouts(state, target):
    # ROTATE and STRIKE time out at rest (the next test); in ROTATE still judged tipping (lying off
    # its base: at rest on it with the flag cleared, ROTATE ends at once, `STILL_ON_BASE`)
    still = Inputs(at_rest=True, tipping=state is State.ROTATE)
    machine = StepMachine(state=state, entered=0.0)
    assert machine.tick(still, TIMEOUTS[state] - 0.01) == []
    (_, to, reason), = machine.tick(still, TIMEOUTS[state] + 0.01)
    assert to is target and reason.startswith("timeout")
    late = StepMachine(state=state, entered=1000.0)  # the time in the state counts, not the clock
    assert late.tick(still, 1000.5) == []
    (_, to, _), = late.tick(still, 1000.0 + TIMEOUTS[state])  # exactly the timeout: it fires
    assert to is target


@pytest.mark.parametrize("state", [State.ROTATE, State.STRIKE])
def test_a_tip_times_out_only_once_the_robot_is_at_rest(state):
    """A robot still rolling at the ROTATE or STRIKE timeout may yet land: the timeout waits for
    rest, `rest_wait` s at most (before, it fired while the robot rolled on, and the step counted
    as failed and as completed)."""
    machine = StepMachine(state=state, entered=0.0, rest_wait=2.0)
    rolling = Inputs(at_rest=False)
    assert machine.tick(rolling, TIMEOUTS[state] + 0.01) == []
    assert machine.tick(rolling, TIMEOUTS[state] + 1.99) == []
    (_, to, reason), = machine.tick(Inputs(landed=True), TIMEOUTS[state] + 1.0)  # it lands meanwhile
    assert to is State.RECOVER and not reason.startswith("timeout")
    machine = StepMachine(state=state, entered=0.0, rest_wait=2.0)
    (_, to, reason), = machine.tick(Inputs(at_rest=True, tipping=True), TIMEOUTS[state] + 0.5)
    assert to is State.RECOVER and reason.startswith("timeout")
    machine = StepMachine(state=state, entered=0.0, rest_wait=2.0)
    (_, to, reason), = machine.tick(rolling, TIMEOUTS[state] + 2.0)  # the bound
    assert to is State.RECOVER and reason.startswith("timeout")


def simulate_step(structure, noise_scale=1.0, seed=0):
    robot = SimulatedRobot(structure, config=SimConfig(accel_noise=0.05 * noise_scale, gyro_noise=0.005 * noise_scale,
                                                        seed=seed))  # fmt: skip
    library = load_shipped_library(structure)
    table = stability.step_table(structure)
    kind = structure.step_types[0]
    row = next(r for r in table.select(kind.base, kind.landing) if table.base[r] == robot.base)
    policy = library.find(kind.name, robot.base, (int(table.a[row]), int(table.b[row])))
    detector = TipStrikeDetector(structure, robot.base)
    detector.set_shape(robot.shape)
    held = relax(structure, np.array(policy.lengths), start=robot.shape).positions[0]
    detector.set_step_shape(pose.align_shape(held, robot.shape))  # as the controller: it lands deformed
    detector.align_to_base()
    events = {"tip": None, "strike": None, "landed": None}
    robot.set_targets(dict(enumerate(policy.lengths)))
    start_base = robot.base
    for _ in range(600):
        robot.advance(0.02)
        out = detector.update([ImuSample(t, a, g) for t, a, g in robot.take_imu()], robot.time)
        if out.tipping and events["tip"] is None:
            events["tip"] = robot.time
        if out.strike and events["strike"] is None:
            events["strike"] = robot.time
        if out.landed_face is not None:
            events["landed"] = (robot.time, out.landed_face)
            break
    return robot, events, start_base


@pytest.mark.parametrize("noise", [1.0, 4.0])
def test_detector_sees_tip_strike_and_the_new_face(six_rod, noise):
    robot, events, start = simulate_step(six_rod, noise)
    assert robot.landings >= 1 and robot.base != start
    first_landing = robot.history[0]["time"]
    assert events["tip"] is not None and events["tip"] < first_landing
    assert events["strike"] is not None and abs(events["strike"] - first_landing) < 0.05
    assert events["landed"][1] == robot.history[0]["base"]


def test_detector_does_not_fire_at_rest(twelve_rod):
    robot = SimulatedRobot(twelve_rod, config=SimConfig(accel_noise=0.2, gyro_noise=0.02))
    detector = TipStrikeDetector(twelve_rod, robot.base)
    detector.set_shape(robot.shape)
    detector.align_to_base()
    for _ in range(250):
        robot.advance(0.02)
        out = detector.update([ImuSample(t, a, g) for t, a, g in robot.take_imu()], robot.time)
        assert not out.tipping and not out.strike and out.landed_face is None
    assert out.at_rest and out.tilt < math.radians(3)


def test_break_detector_debounces_masks_and_latches():
    detector = CableBreakDetector(3)
    predicted = np.array([10.0, 10.0, 0.5])  # cable 2 predicted slack: never flagged
    measured = np.array([10.0, 0.1, 0.0])
    assert detector.update(0.0, measured, predicted) == []
    assert detector.update(0.1, measured, predicted) == []
    assert detector.update(0.15, measured, predicted, masked=True) == []  # the strike resets it
    assert detector.update(0.2, measured, predicted) == []
    assert detector.update(0.45, measured, predicted) == [1]
    assert detector.update(0.6, measured, predicted) == [] and detector.flagged == [1]


@pytest.mark.parametrize("hal", ["sim", "can-virtual", "serial-pty"])
def test_bench_run_rolls_toward_the_goal_on_every_hal(tmp_path, hal):
    result = run_bench(load_scene(), hal, 4, tmp_path)
    summary = result.summary
    assert summary["steps_completed"] == 4 and summary["landings"] >= 4 and result.refused == 0
    assert summary["final_position"][0] > 0.5 and summary["base_agrees"]
    events = read_log(result.log)
    transitions = [e for e in events if e["event"] == "transition"]
    assert {"from", "to"} <= set(transitions[0]) and events[-1]["event"] == "summary"
    assert [e["to"] for e in transitions[:3]] == ["DEFORM", "ROTATE", "STRIKE"]


def test_cable_break_mid_run_is_detected_recomputed_and_rolling_resumes(tmp_path):
    result = run_bench(load_scene(ROOT / "onboard/app/scenes/six-rod-cable-break.yaml"), "sim", 6, tmp_path)
    summary = result.summary
    breaks = [f for f in summary["failures"] if f["kind"] == "cable_break"]
    assert [f["cable"] for f in breaks] == ["0-4"] and summary["recomputes"] >= 1
    events = read_log(result.log)
    injected = next(e["t"] for e in events if e["event"] == "injected")
    assert any(e["event"] == "landing" and e["t"] > injected for e in events)
    assert summary["steps_completed"] >= 4 and summary["broken"] == ["0-4"]


def test_estop_stops_every_actuator_within_one_cycle(tmp_path, six_rod):
    from tensegrity_roll.hal.rig import make_rig
    from tensegrity_roll.onboard.autonomy.controller import Controller
    from tensegrity_roll.onboard.autonomy.runlog import RunLog

    robot = SimulatedRobot(six_rod)
    rig = make_rig("can-virtual", robot)
    controller = Controller(six_rod, load_shipped_library(six_rod), rig.actuators, rig.imu,
                            RunLog(tmp_path / "log.jsonl"), robot.base)  # fmt: skip
    try:
        for _ in range(40):  # deforming
            rig.advance(0.02)
            controller.tick(robot.time)
        assert controller.machine.state is State.DEFORM
        rig.actuators.estop()
        controller.tick(robot.time)
        rig.advance(0.02)  # one cycle: the e-stop frame reaches the boards
        frozen = robot.lengths.copy()
        for _ in range(25):
            rig.advance(0.02)
            controller.tick(robot.time)
        assert controller.machine.state is State.ESTOP
        assert np.array_equal(robot.lengths, frozen)
    finally:
        rig.close()


def test_bench_cli_json(tmp_path):
    process = subprocess.run([*CLI, "bench", "--steps", "2", "--json", "--out",
                              str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert process.returncode == 0, process.stderr
    data = json.loads(process.stdout)
    for key in ("steps_attempted", "steps_completed", "landings", "failures_detected", "recomputes",
                "final_position", "distance_travelled", "log"):  # fmt: skip
        assert key in data
    assert Path(data["log"]).exists() and Path(data["path_png"]).stat().st_size > 1000


def test_bad_scene_is_a_clear_error(tmp_path):
    scene = tmp_path / "bad.yaml"
    scene.write_text("robot: six-rod\nfaults: [{kind: meteor, at_step: 1}]\n")
    process = subprocess.run([*CLI, "bench", "--scene", str(scene)], cwd=ROOT,
                             capture_output=True, text=True, timeout=60)  # fmt: skip
    assert process.returncode == 2 and "faults[0].kind must be one of" in process.stderr


def test_twelve_rod_rolls_straight(tmp_path):
    result = run_bench(load_scene(ROOT / "onboard/app/scenes/twelve-rod-straight.yaml"), "sim", 10, tmp_path)
    summary = result.summary
    assert summary["steps_completed"] == 10 and summary["failures_detected"] == 0
    width = 0.45 / (1 + np.sqrt(2)) * 2  # a rectangle's width at the start shape, m
    assert abs(summary["true_position"][1]) < width and summary["true_position"][0] > 1.0


def test_jam_and_imu_dropout_are_recorded_and_rolling_goes_on(tmp_path):
    result = run_bench(load_scene(ROOT / "onboard/app/scenes/six-rod-jam.yaml"), "sim", 6, tmp_path)
    summary = result.summary
    assert [f["cable"] for f in summary["failures"] if f["kind"] == "jam"] == ["0-10"]
    assert summary["jammed"] == {"0-10": pytest.approx(0.3)} and summary["steps_completed"] >= 4
    events = read_log(result.log)
    assert any(e["event"] == "injected" and e["kind"] == "imu_dropout" for e in events)


def test_an_incline_is_modelled_only_when_the_scene_asks(tmp_path):
    scene = load_scene(ROOT / "onboard/app/scenes/six-rod-incline.yaml")
    assert scene.incline == pytest.approx(math.radians(5)) and load_scene().incline == 0
    result = run_bench(scene, "sim", 3, tmp_path)
    assert result.summary["landings"] >= 3 and result.refused == 0


def test_run_command_refuses_a_silent_bus_and_bad_configs(tmp_path):
    config = tmp_path / "robot.yaml"
    config.write_text("robot: six-rod\nstart: [0, 4, 8]\nhal: {kind: can, interface: virtual, channel: silent-bus}\n"
                      f"imu: {{port: 'loop://'}}\nlog: {tmp_path}\n")  # fmt: skip
    process = subprocess.run([*CLI, "run", "--config", str(config)], cwd=ROOT,
                             capture_output=True, text=True, timeout=60)  # fmt: skip
    assert process.returncode == 3 and "no feedback from boards" in process.stderr and "Traceback" not in process.stderr
    assert json.loads(process.stdout)["outcome"] == "activation failed"  # a device fault: the summary still comes
    config.write_text("robot: six-rod\nhal: {kind: can}\n")
    process = subprocess.run([*CLI, "run", "--config", str(config)], cwd=ROOT,
                             capture_output=True, text=True, timeout=60)  # fmt: skip
    assert process.returncode == 2 and "imu.port" in process.stderr and "Traceback" not in process.stderr


def test_a_wrong_base_belief_is_corrected_from_gravity(tmp_path, six_rod):
    from tensegrity_roll.hal.rig import make_rig
    from tensegrity_roll.onboard.autonomy.controller import Controller
    from tensegrity_roll.onboard.autonomy.runlog import RunLog

    robot = SimulatedRobot(six_rod)
    wrong = next(f for f, face in enumerate(six_rod.faces) if face.kind == "closed" and f != robot.base)
    rig = make_rig("sim", robot)
    log = RunLog(tmp_path / "log.jsonl")
    controller = Controller(six_rod, load_shipped_library(six_rod), rig.actuators, rig.imu, log, wrong)
    try:
        for _ in range(60):
            rig.advance(0.02)
            controller.tick(robot.time)
    finally:
        rig.close()
        log.close()
    assert controller.base == robot.base
    assert any(e["event"] == "fault" and e["name"] == "BASE_CORRECTED" for e in read_log(tmp_path / "log.jsonl"))


def test_a_tip_that_does_not_happen_leaves_no_tipping_flag_at_rest(six_rod):
    """A burst of rotation sets the tipping flag; once the robot lies still on its base again
    (it never tilted past `tip_tilt`), the flag is gone, without a landing — a flag left over made
    the controller leave REST for ROTATE again and again with the robot lying still."""
    detector = TipStrikeDetector(six_rod, 0)
    detector.set_shape(relax(six_rod).positions[0])
    detector.align_to_base()
    down = detector.down.copy()
    still = -GRAVITY * down
    samples = [ImuSample(k * 0.005, still, np.zeros(3)) for k in range(40)]
    samples += [ImuSample(0.2 + k * 0.005, still, down) for k in range(20)]  # 1 rad/s about the vertical
    out = detector.update(samples, samples[-1].time)
    assert out.tipping
    rest = [ImuSample(0.3 + k * 0.005, still, np.zeros(3)) for k in range(1, 150)]
    out = detector.update(rest, rest[-1].time)
    assert not out.tipping and out.landed_face is None and out.at_rest


def test_break_detector_names_one_cable_at_a_time_the_most_evident_first():
    """Two cables slack at once: only the one furthest below its prediction is named; the failure
    monitor predicts again with it broken before the other is judged (a cable that went slack
    because the load moved is not a break)."""
    detector = CableBreakDetector(3)
    predicted, measured = np.array([10.0, 12.0, 10.0]), np.array([0.5, 0.1, 10.0])
    assert detector.update(0.0, measured, predicted) == []
    assert detector.update(0.25, measured, predicted) == [1]
    assert detector.update(0.3, measured, predicted) == [0] and detector.flagged == [1, 0]
