"""The controller's model of the robot at rest under its weight: the break detector's tension
prediction and the detector's face normals after a cable break (issue 13: a cable that goes slack
because the load moved is not a break; a sagging robot lying still is not tipped)."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.hal.interfaces import ImuSample
from tensegrity_roll.onboard.autonomy.failure_monitor import FailureMonitor, MonitorConfig
from tensegrity_roll.onboard.autonomy.imu_detect import TipStrikeDetector
from tensegrity_roll.onboard.autonomy.rest_normals import RestNormals, face_normals
from tensegrity_roll.onboard.autonomy.sensing import Reading
from tensegrity_roll.onboard.autonomy.stepper import State
from tensegrity_roll.onboard.physics import ground, pose
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.physics.stability import face_index


def _cable(structure, name):
    return [f"{a}-{b}" for a, b in structure.cables].index(name)


def test_a_cable_the_weight_leaves_slack_after_a_break_is_not_broken(six_rod):
    """Six-rod at rest on [3, 11, 7] with 0-4 broken: under its weight 2-11 goes slack (the dynamic
    world measures 0 N; the gravity-free model says 7 N). Only 0-4 is named."""
    structure, broken = six_rod, _cable(six_rod, "0-4")
    base = face_index(structure, (3, 11, 7))
    free = relax(structure, broken=[broken])
    resting = ground.settle(structure, free, base, broken=[broken]).equilibrium
    assert resting.tensions[0, _cable(structure, "2-11")] < 0.5 < 3.0 < free.tensions[0, _cable(structure, "2-11")]
    lengths = np.array(structure.d_neutral, dtype=float)
    reading = Reading(lengths=lengths, velocity=np.zeros_like(lengths), tensions=resting.tensions[0], imu=[],
                      estop=False, fault=None, blocks_motion=False)  # fmt: skip
    monitor = FailureMonitor(structure, MonitorConfig())
    shape = relax(structure).positions[0]
    for tick in range(100):  # 2 s at 50 Hz, at rest
        for failure in monitor.update(tick * 0.02, reading, State.REST, lengths, shape, -np.inf, base):
            shape = relax(structure, broken=sorted(monitor.broken)).positions[0]
            assert failure.kind == "cable_break"
    assert monitor.broken == {broken}
    monitor.close()


def test_the_face_normals_at_rest_after_a_break_are_the_sagging_robots(six_rod):
    """The dynamic world, 0-4 broken, at rest on [3, 11, 7]: its IMU's gravity is 8° off the
    gravity-free broken shape's base normal and within 1° of the resting shape's."""
    dynamic = pytest.importorskip("tensegrity_roll.hal.world.dynamic")
    structure, broken = six_rod, _cable(six_rod, "0-4")
    base = face_index(structure, (3, 11, 7))
    world = dynamic.DynamicRobot(structure, base)
    world.break_cable(broken)
    world.advance(4.0)
    assert world.base == base
    samples = [ImuSample(t, a, g) for t, a, g in world.take_imu()]
    reference = relax(structure).positions[0]  # the body frame: the start shape, as the controller's
    free = relax(structure, broken=[broken], start=reference)
    shape = pose.align_shape(free.positions[0], reference)
    normals = RestNormals(structure, reference, background=False)
    normals.request(free, [broken])
    model = normals.take()
    assert model is not None and not normals.pending
    rest = model.normals
    tilts = []
    for resting in (None, model):
        detector = TipStrikeDetector(structure, base)
        detector.set_shape(shape)
        if resting is not None:
            detector.set_rest(resting)
        out = detector.update(samples, world.time)
        tilts.append(np.degrees(out.tilt))
    assert tilts[0] > 5.0 and tilts[1] < 1.0 and detector.resting_face() == base
    assert np.degrees(np.arccos(face_normals(structure, shape)[base] @ rest[base])) > 5.0


def test_a_break_while_the_robot_lies_still_after_an_unplanned_tip_is_found(tmp_path):
    """Dynamic world, six-rod, 0-4 breaks before the first step: the robot rolls off its base and
    lies on the merged facet [0, 2, 4, 8] tilted 14–22° off every intact normal, in STRIKE. Before,
    the break detector was masked there, the landing was never recognised and the run ended in the
    cycle guard; the detectors now judge the robot lying still in any state."""
    pytest.importorskip("tensegrity_roll.hal.world.dynamic")
    from tensegrity_roll.onboard.app.bench import run_bench
    from tensegrity_roll.onboard.app.scene import load_scene

    scene = tmp_path / "scene.yaml"
    scene.write_text("robot: six-rod\ngoal: [3.0, 0.0]\nsteps: 1\nfaults:\n"
                     "  - {kind: cable_break, cable: \"0-4\", at_step: 1}\n")  # fmt: skip
    summary = run_bench(load_scene(scene), "sim", None, tmp_path, world="dynamic").summary
    assert summary["broken"] == ["0-4"] and summary["tip_cycles_cut"] == 0
    assert summary["outcome"] == "steps done" and summary["landings"] >= 1


@pytest.mark.parametrize("moved, named", [(0.0, True), (5e-3, False)])
def test_a_prediction_of_lengths_the_cables_have_left_judges_no_break(six_rod, moved, named):
    """Deforming, with the last prediction made at the neutral lengths (no new one due): a taut
    cable read at 0 N is named broken while the lengths are those predicted, not once the
    actuators have moved the cables `moved` m on (the bench's false breaks of 1-7 and 6-9 mid-step)."""
    structure, cable = six_rod, _cable(six_rod, "1-7")
    free = relax(structure)
    neutral = np.array(structure.d_neutral, dtype=float)
    monitor = FailureMonitor(structure, MonitorConfig(predict_period=1e9))
    at_rest = Reading(lengths=neutral, velocity=np.zeros_like(neutral), tensions=free.tensions[0], imu=[],
                      estop=False, fault=None, blocks_motion=False)  # fmt: skip
    assert monitor.update(0.0, at_rest, State.DEFORM, neutral, free.positions[0], -np.inf, 0) == []
    tensions = free.tensions[0].copy()
    tensions[cable] = 0.0
    lengths = neutral + moved
    reading = Reading(lengths=lengths, velocity=np.full_like(neutral, 0.05), tensions=tensions, imu=[],
                      estop=False, fault=None, blocks_motion=False)  # fmt: skip
    found = [f for tick in range(1, 150) for f in monitor.update(tick * 0.02, reading, State.DEFORM, lengths,
                                                                  free.positions[0], -np.inf, 0)]  # fmt: skip
    assert [f.cable for f in found if f.kind == "cable_break"] == ([cable] if named else [])
    monitor.close()
