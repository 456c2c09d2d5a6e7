"""The faces a sagging robot rests on together, and landings the tip thresholds never see (issue 13:
the six-rod break scene in the dynamic world — five steps failed "no tip" after 0-4 broke)."""

from __future__ import annotations

import math

import numpy as np
from tensegrity_roll.hal.interfaces import ImuSample
from tensegrity_roll.onboard.autonomy.imu_detect import GRAVITY, TipStrikeDetector
from tensegrity_roll.onboard.autonomy.rest_normals import RestModel, rest_model
from tensegrity_roll.onboard.physics import pose, stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.physics.stability import face_index

RATE = 200.0  # Hz, the IMU


def _cable(structure, name):
    return [f"{a}-{b}" for a, b in structure.cables].index(name)


def _steps(structure, model, nodes):
    return {(tuple(structure.faces[f].nodes), tuple(sorted(e))) for f, e in model.steps_from(structure, face_index(
        structure, nodes))}  # fmt: skip


def test_a_broken_six_rod_rests_on_two_faces_at_once_and_their_shared_edge_is_no_step(six_rod):
    """0-4 broken: under its weight the robot on [1, 7, 10] has node 3 down too (the dynamic world
    lies on 1-10-7-3), so [1, 7, 10] and [1, 3, 7] are one rest and 1-7 is no step (two steps over
    it failed "no tip"); [0, 4, 8] and [0, 2, 4], which the break merges, are one rest. Intact, every
    face is its own rest and its own edges are the steps."""
    structure, broken = six_rod, [_cable(six_rod, "0-4")]
    reference = relax(structure).positions[0]
    model = rest_model(structure, relax(structure, broken=broken, start=reference), reference, broken)
    face = face_index(structure, (1, 7, 10))
    assert model.same_rest(structure, face, face_index(structure, (1, 3, 7)))
    assert model.same_rest(structure, face_index(structure, (0, 4, 8)), face_index(structure, (0, 2, 4)))
    assert not model.same_rest(structure, face, face_index(structure, (1, 10, 8)))
    assert _steps(structure, model, (1, 7, 10)) == {((1, 7, 10), (7, 10)), ((1, 7, 10), (1, 10))}
    assert _steps(structure, model, (1, 3, 7)) == _steps(structure, model, (1, 7, 10))  # the same rest, either name
    intact = rest_model(structure, relax(structure, start=reference), reference, [])
    assert all(intact.rest_of(structure, f) == [f] for f in range(len(structure.faces)))
    assert _steps(structure, intact, (0, 4, 8)) == {((0, 4, 8), (0, 4)), ((0, 4, 8), (4, 8)), ((0, 4, 8), (0, 8))}


def _roll(detector, start, end, rate, rest=1.0, t0=0.0):
    """Feed the detector a robot whose gravity turns from body direction `start` to `end` at `rate`
    rad/s from `t0` s, then lies still `rest` s; returns the faces it reported landed on."""
    axis = np.cross(start, end)
    angle = math.asin(float(np.linalg.norm(axis)))
    axis /= np.linalg.norm(axis)
    landed, t = [], 0.0
    for k in range(int((angle / rate + rest) * RATE)):
        t = k / RATE
        turned = min(rate * t, angle)
        down = pose.rotation(axis, turned) @ start
        gyro = -rate * axis if rate * t < angle else np.zeros(3)
        out = detector.update([ImuSample(t0 + t, -GRAVITY * down, gyro)], t0 + t)
        if out.landed_face is not None:
            landed.append(out.landed_face)
            detector.reset_base(out.landed_face)
    return landed


def _detector(structure, base, other, apart):
    """A detector on `base` whose faces' normals are far from gravity but for `base` (straight down)
    and `other` (`apart` rad from it)."""
    detector = TipStrikeDetector(structure, base)
    normals = np.tile([0.0, 0.0, 1.0], (len(structure.faces), 1))
    normals[base] = [0.0, 0.0, -1.0]
    normals[other] = pose.rotation(np.array([1.0, 0, 0]), apart) @ normals[base]
    detector.normals = normals
    return detector, normals


def test_a_slow_roll_onto_a_near_face_is_a_landing(six_rod):
    """A damaged robot rolls onto a face 13° away at 0.2 rad/s: neither the tilt (15°) nor the rate
    (0.7 rad/s) threshold is reached, so the detector used to see no tip and no landing (the step
    counted "no tip" while the robot lay on its planned face). At rest nearer that face than the
    base's, it is a landing."""
    base, other = face_index(six_rod, (1, 10, 8)), face_index(six_rod, (1, 7, 10))
    detector, normals = _detector(six_rod, base, other, math.radians(13))
    assert _roll(detector, normals[base], normals[other], 0.2) == [other]


def _hold(detector, down, start, seconds):
    """The robot lying still with gravity at body direction `down` from `start` s for `seconds`."""
    for k in range(int(seconds * RATE)):
        t = start + k / RATE
        detector.update([ImuSample(t, -GRAVITY * down, np.zeros(3))], t)


def _one_rest(six_rod):
    """A detector on [0, 4, 8] whose rest model has it and [0, 2, 4] as one rest, their resting
    normals 13° apart and the base's 6° off its gravity-free normal (the sag)."""
    base, other = face_index(six_rod, (0, 4, 8)), face_index(six_rod, (0, 2, 4))
    detector, rest = _detector(six_rod, base, other, math.radians(13))
    free = rest.copy()
    free[base] = pose.rotation(np.array([0.0, 1, 0]), math.radians(6)) @ rest[base]
    detector.normals = free
    contacts = [frozenset(f.nodes) for f in six_rod.faces]
    contacts[base] = contacts[other] = frozenset({0, 2, 4, 8})
    detector.set_rest(RestModel(rest, tuple(contacts), tuple(True for _ in contacts)))
    return detector, base, other, rest, free


def test_faces_of_one_rest_are_the_base_not_a_landing(six_rod):
    """The same roll between [0, 4, 8] and [0, 2, 4], one rest (their settled shapes lie on all four
    nodes), once the robot lying still is seen to sag: shifting its weight on its base is no landing."""
    detector, base, other, rest, _ = _one_rest(six_rod)
    _hold(detector, rest[base], 0.0, 0.3)
    assert detector.sags
    assert _roll(detector, rest[base], rest[other], 0.2, t0=0.3) == []
    assert detector.resting_face() == base and detector._tilt() < 1e-3


def test_a_robot_without_weight_is_not_seen_to_sag_and_its_faces_stay_apart(six_rod):
    """Lying on the gravity-free normal (the quasi-static world): no sag, each face its own rest —
    the planner steps over the edges a rest's faces share, and such a step is a landing."""
    detector, base, other, _, free = _one_rest(six_rod)
    _hold(detector, free[base], 0.0, 0.3)
    assert not detector.sags and not detector.same_rest(base, other)


def test_a_landing_is_matched_to_the_worlds_rest_on_the_same_nodes_whatever_its_name():
    """The world names the sagging six-rod's rest on 1-10-8-6-3 [1, 10, 8], the controller [1, 8, 6]."""
    from tensegrity_roll.onboard.app.bench import landing_latency

    world = [{"rested": 1.0, "nodes": [1, 10, 8], "contact": [1, 3, 6, 8, 10]}]
    assert landing_latency([{"time": 1.25, "face": [1, 8, 6]}], world)["values"] == [0.25]
    assert landing_latency([{"time": 1.25, "face": [1, 7, 10]}], world)["unmatched"] == 1


def test_the_detector_lists_the_faces_gravity_passed_on_a_roll(six_rod):
    """A roll over two faces and back over one: `rolled` is the way, cut back where it returned."""
    base, first, second = 0, 1, 2
    detector, normals = _detector(six_rod, base, first, math.radians(40))
    normals[second] = pose.rotation(np.array([1.0, 0, 0]), math.radians(80)) @ normals[base]
    _roll(detector, normals[base], normals[second], 1.0, rest=0.0)
    assert detector.rolled[:2] == [first, second]
    _roll(detector, normals[second], normals[first], 1.0, rest=0.0, t0=1.5)
    assert detector.rolled[-1] == first and second not in detector.rolled


def test_an_over_roll_moves_the_odometry_over_every_face_the_imu_saw(twelve_rod):
    """Twelve-rod, dynamic world: a DP step from [0, 16, 18, 6] over 18-16 rolled on to [2, 4, 19, 17],
    four faces away. Seated in place, the odometry was 1.47 m off after ten such steps; it now
    tips over each face passed, as that many landings would (a gap of one face filled)."""
    from tensegrity_roll.onboard.autonomy.odometry import Odometry, chain

    structure = twelve_rod
    way = [face_index(structure, n) for n in ((16, 22, 20, 18), (1, 7, 20, 22), (1, 22, 10))]
    start = face_index(structure, (0, 16, 18, 6))
    assert chain(structure, start, [way[0], way[2]]) == way  # [1, 7, 20, 22] filled in (a shortest chain)
    assert chain(structure, start, [start]) == []
    shape = relax(structure).positions[0]
    once, stepwise = (Odometry(structure, shape, start, (0.0, 0.0)) for _ in range(2))
    once.land(way[2], rolled=[way[0]])
    for face in way:
        stepwise.land(face)
    assert once.base == way[2] and np.allclose(once.world(), stepwise.world())


def test_a_landed_robot_still_rocking_on_its_face_is_recognised_within_0_3_s(six_rod):
    """Issue 13: the landing within 0.3 s of the robot coming to rest (its base nodes stopping). In the
    dynamic world a six-rod landed on [4, 6, 8] rocks and rings for 0.8 s after that (|a| 1–4 m/s²
    off g, |ω| 0.2–0.5 rad/s, gravity within 4° of the face's normal): waiting for full stillness
    recognised it 0.79 s late. Synthetic: a tip at 1.5 rad/s onto a face 40° away, then 1.5 s of
    rocking ±1° at 3 Hz and a ±2 m/s² ring at 8 Hz."""
    base, other = 0, 1
    detector, normals = _detector(six_rod, base, other, math.radians(40))
    axis = np.array([1.0, 0, 0])
    assert _roll(detector, normals[base], normals[other], 1.5, rest=0.0) == []  # rolling: not yet
    landed_at, start = None, 40 / 1.5 * math.pi / 180
    for k in range(int(1.5 * RATE)):
        t = start + k / RATE
        phase = 2 * math.pi * 3.0 * (t - start)
        down = pose.rotation(axis, math.radians(1.0) * math.sin(phase)) @ normals[other]
        gyro = -math.radians(1.0) * 2 * math.pi * 3.0 * math.cos(phase) * axis
        ring = 2.0 * math.sin(2 * math.pi * 8.0 * (t - start))
        out = detector.update([ImuSample(t, -(GRAVITY + ring) * down, gyro)], t)
        if out.landed_face is not None and landed_at is None:
            landed_at = t
            assert out.landed_face == other
    assert landed_at is not None and landed_at - start < 0.3


def _broken_controller(structure, base_nodes, log_path):
    """A controller (no HAL, logging to `log_path`) believing it rests on `base_nodes` with 0-4
    broken, its rest model known and the robot seen to sag (so [1, 3, 7] and [1, 7, 10] are one rest)."""
    from tensegrity_roll.onboard.autonomy.controller import Controller
    from tensegrity_roll.onboard.autonomy.runlog import RunLog
    from tensegrity_roll.policies.library import load_shipped_library

    broken = [_cable(structure, "0-4")]
    controller = Controller(structure, load_shipped_library(structure), None, None, RunLog(log_path),
                            face_index(structure, base_nodes))  # fmt: skip
    controller.monitor.broken.update(broken)
    controller._relax_neutral()
    reference = controller.odometry.shape
    free = relax(structure, broken=broken, start=reference)
    controller.detector.set_rest(rest_model(structure, free, reference, broken))
    controller.detector.sags = True
    return controller


def test_a_step_planned_from_the_other_face_of_the_rest_tips_from_that_face(six_rod, tmp_path):
    """Review: the planner steps out of a two-face rest from the face that holds the edge ([1, 7, 10]
    over 7-10) while the odometry believes [1, 3, 7]. The landing used to chain [1, 3, 7] → [1, 7, 10]
    → landing: a tip over 1-7 that never happened moved the pose by centimetres. Now the pose tips
    from [1, 7, 10] only, as an odometry seated there would."""
    from types import SimpleNamespace

    from tensegrity_roll.onboard.autonomy.odometry import Odometry
    from tensegrity_roll.onboard.autonomy.stepper import State

    structure = six_rod
    controller = _broken_controller(structure, (1, 3, 7), tmp_path / "log.jsonl")
    holder = face_index(structure, (1, 7, 10))
    assert controller.detector.same_rest(controller.base, holder)
    landing = next(f for f, face in enumerate(structure.faces)
                   if f != holder and {7, 10} <= set(face.nodes))  # fmt: skip
    shape, start = controller.odometry.shape, controller.odometry.gcom()[:2]
    expected = Odometry(structure, shape, holder, (0.0, 0.0))
    expected.rotation, expected.translation = controller.odometry.rotation.copy(), controller.odometry.translation
    expected.seat(holder)
    expected.land(landing)
    phantom = Odometry(structure, shape, controller.base, tuple(start))
    phantom.rotation, phantom.translation = controller.odometry.rotation.copy(), controller.odometry.translation
    phantom.land(landing)
    request = controller._plan_request()
    row = stability.step_table(structure).find(holder, 7, 10)
    predicted = controller.planner._landing_position(request, row)  # the planner's view of the same tip
    controller.machine.state = State.ROTATE
    controller._step = SimpleNamespace(base=holder, policy=SimpleNamespace(landing=landing))
    controller._landed(1.0, landing)
    assert controller.base == landing
    assert np.allclose(controller.odometry.world(), expected.world(), atol=1e-9)
    assert np.linalg.norm(phantom.gcom() - expected.gcom()) > 0.01  # what the old chain did
    assert np.allclose(predicted, controller.odometry.gcom()[:2], atol=1e-9)
    controller.log.close()


def test_a_roll_at_rest_voids_the_plan_made_from_the_old_base(six_rod, tmp_path):
    """Review: a slow roll seen in REST (or a base corrected from gravity) left the plan, or the
    search still running, made from the old base: the step then started from the wrong face. The
    plan and the pending search are dropped; the roll is an unplanned landing, no step made."""
    controller = _broken_controller(six_rod, (1, 3, 7), tmp_path / "log.jsonl")
    controller.planner.request(controller._plan_request())  # inline: its result waits to be taken
    elsewhere = face_index(six_rod, (1, 10, 8))
    controller._landed(1.0, elsewhere)
    assert controller.planner.poll() is None and controller.plan is None
    summary = controller.summary()
    assert summary["steps_completed"] == 0 and summary["unplanned_landings"] == 1
    assert controller.base == elsewhere
    controller.log.close()


def test_a_roll_seen_in_the_tick_a_plan_would_be_taken_starts_no_step_without_a_plan(six_rod, tmp_path):
    """Review: the landing used to be handled after the plan was taken and the machine's inputs were
    built, so a roll seen at rest in that tick dropped the plan while the machine still went to
    DEFORM — with no step, commanding the previous step's lengths. Now the landing comes first:
    the plan, if any, is made from the new base."""
    from dataclasses import replace

    from tensegrity_roll.hal.rig import make_rig
    from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
    from tensegrity_roll.onboard.autonomy.controller import Controller
    from tensegrity_roll.onboard.autonomy.runlog import RunLog
    from tensegrity_roll.onboard.autonomy.stepper import State
    from tensegrity_roll.policies.library import load_shipped_library

    robot = SimulatedRobot(six_rod)
    rig = make_rig("sim", robot)
    controller = Controller(six_rod, load_shipped_library(six_rod), rig.actuators, rig.imu,
                            RunLog(tmp_path / "log.jsonl"), robot.base)  # fmt: skip
    neighbour = int(stability.step_table(six_rod).neighbour[stability.step_table(six_rod).base == robot.base][0])
    seen, real = [], controller.detector.update

    def rolled_once(samples, now):
        out = real(samples, now)
        if out.at_rest and controller.machine.state is State.REST and controller.plan is None and not seen:
            seen.append(now)
            return replace(out, landed_face=neighbour)
        return out

    controller.detector.update = rolled_once
    try:
        while not seen and robot.time < 5.0:
            rig.advance(0.02)
            controller.tick(robot.time)
    finally:
        rig.close()
        controller.close()
        controller.log.close()
    assert seen and controller.base == neighbour
    assert controller.machine.state is State.REST or (controller._step is not None and
                                                      controller._step.base == neighbour)  # fmt: skip
