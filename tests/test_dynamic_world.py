"""The dynamic (MuJoCo) world: validation against relaxation and the landing prediction, the plant
interface, faults, and a short bench run. Horizons are short to keep the MuJoCo time small."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tensegrity_roll.hal.world.dynamic import DynamicConfig, DynamicRobot
from tensegrity_roll.hal.world.factory import make_world
from tensegrity_roll.hal.world.plant import Plant
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import load_shipped_library

SETTLE = DynamicConfig(gravity=False, ground=False, cable_damping=30.0, presettle=0.0)


def _lengths(structure, positions):
    return np.linalg.norm(positions[structure.cables[:, 1]] - positions[structure.cables[:, 0]], axis=1)


@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_without_gravity_it_settles_to_the_relaxed_shape(robot, request):
    structure = request.getfixturevalue(robot)
    policy = load_shipped_library(structure).policies[0]
    world = DynamicRobot(structure, config=SETTLE)
    world.set_targets(dict(enumerate(policy.lengths)))
    assert world.settle(12.0), "did not come to rest"
    assert np.allclose(world.lengths, policy.lengths)
    relaxed = relax(structure, np.array(policy.lengths)).positions[0]
    assert np.abs(world.cable_lengths() - _lengths(structure, relaxed)).max() <= 1e-3  # m


@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_gravity_sags_the_robot_a_little(robot, request):
    structure = request.getfixturevalue(robot)
    world = DynamicRobot(structure, config=DynamicConfig(presettle=0.0, cable_damping=30.0))
    start = world.world_positions()
    assert world.settle(10.0)
    drop = (stability.centre_of_mass(structure, start[None]) - stability.centre_of_mass(structure,
                                                                                    world.world_positions()[None]))[0]
    assert 1e-4 < drop[2] < 0.05  # m: it sags, but stays a sphere on its base
    assert world.touching()[list(structure.faces[world.base].nodes)].all()
    assert world.landings == 0


@pytest.mark.parametrize(("robot", "index"), [("six_rod", 0), ("twelve_rod", 0)])
def test_slow_damped_tip_lands_on_the_predicted_face(robot, index, request):
    structure = request.getfixturevalue(robot)
    policy = load_shipped_library(structure).policies[index]
    world = DynamicRobot(structure, policy.base, DynamicConfig(body_damping=2.0, cable_damping=30.0))
    world.set_targets(dict(enumerate(policy.lengths)))
    base = set(structure.faces[policy.base].nodes)
    touched: set[int] = set()
    while not touched and world.time < 15.0:
        world.advance(0.01)
        touched = set(np.nonzero(world.touching())[0].tolist()) - base
    row = stability.step_table(structure).find(policy.base, *policy.axis)
    shape = relax(structure, np.array(policy.lengths)).positions[0]
    predicted = int(stability.landing(structure, shape[None], np.array([row])).face[0, 0])
    assert touched, "never tipped"
    assert touched <= set(structure.faces[predicted].nodes)
    assert predicted == policy.landing


def test_both_worlds_are_plants_and_the_factory_names_them(six_rod):
    assert isinstance(make_world("quasi-static", six_rod), Plant)
    world = make_world("dynamic", six_rod)
    assert isinstance(world, Plant) and isinstance(world, DynamicRobot)
    assert world.at_rest and world.time == 0.0
    with pytest.raises(TensegrityError, match="unknown world"):
        make_world("lunar", six_rod)


def test_imu_reads_gravity_through_the_base_in_the_model_frame(twelve_rod):
    world = DynamicRobot(twelve_rod, config=DynamicConfig(accel_noise=0.0, gyro_noise=0.0, accel_bias=(0, 0, 0),
                                                          gyro_bias=(0, 0, 0)))  # fmt: skip
    world.advance(0.2)
    samples = world.take_imu()
    assert 35 <= len(samples) <= 45  # 200 Hz
    accel = np.mean([a for _, a, _ in samples], axis=0)
    down = stability.support(twelve_rod, relax(twelve_rod).positions, np.array([
        stability.step_table(twelve_rod).find(world.base, *twelve_rod.faces[world.base].nodes[:2])])).down[0, 0]
    assert np.degrees(np.arccos(-down @ accel / np.linalg.norm(accel))) < 3.0
    assert abs(np.linalg.norm(accel) - 9.80665) < 0.1
    assert np.abs([g for _, _, g in samples]).max() < 0.05  # rad/s at rest


def test_break_removes_the_tendon_and_jam_stops_the_actuator(six_rod):
    world = DynamicRobot(six_rod, config=DynamicConfig(tension_noise=0.0))
    assert world.measured_tensions()[3] > 1.0
    world.break_cable(3)
    world.jam(5)
    world.set_targets({5: float(six_rod.d_min[5]), 6: float(six_rod.d_min[6])})
    world.advance(0.5)
    assert world.measured_tensions()[3] == 0.0 and world.cable_forces()[3] == 0.0
    assert world.lengths[5] == six_rod.d_neutral[5]
    assert world.lengths[6] == pytest.approx(six_rod.d_neutral[6] - 0.05 * 0.5, abs=2e-3)  # the speed limit


def test_bench_in_the_dynamic_world_steps(tmp_path):
    from tensegrity_roll.onboard.app.bench import run_bench
    from tensegrity_roll.onboard.app.scene import load_scene

    result = run_bench(load_scene(), "sim", 2, tmp_path, world="dynamic")
    assert result.summary["world"] == "dynamic"
    assert result.summary["steps_completed"] >= 1 and result.refused == 0
    # every landing the controller recognised is one the world judged (its rigid-body motion
    # stopped on that face), within 0.3 s of that rest (issue 13); the world agrees on the base
    latency = result.summary["landing_latency"]
    assert latency["unmatched"] == 0 and len(latency["values"]) == result.summary["landings"]
    assert latency["max"] <= 0.3 and result.summary["base_agrees"]


def test_scene_world_key(tmp_path):
    from tensegrity_roll.onboard.app.scene import load_scene

    scene = tmp_path / "scene.yaml"
    scene.write_text("robot: six-rod\nworld: dynamic\n")
    assert load_scene(scene).world == "dynamic"
    assert load_scene().world == "quasi-static"
    scene.write_text("robot: six-rod\nworld: lunar\n")
    with pytest.raises(TensegrityError, match="world must be one of"):
        load_scene(scene)


def test_a_pushed_robot_with_spinning_rods_comes_to_rest_where_it_is(twelve_rod):
    """The rods' spin about their own axes follows the robot, and its sway is damped: a robot whose
    rods spin on the ground (as after a landing) and which is pushed stops within a few seconds
    near where it was (with free spin it glided away on its rods, and the twelve-rod swayed on)."""
    structure = twelve_rod
    world = DynamicRobot(structure)
    start = world.gcom_world()
    rods = len(structure.rods)
    world.data.qvel[3:6 * rods:6] = 50.0  # rad/s about each rod's own axis
    world.data.qvel[0:6 * rods:6] += 0.3  # m/s along x
    assert world.settle(4.0), "did not come to rest"
    assert np.linalg.norm(world.gcom_world() - start) < 0.05  # m
    assert world.base == world.resting_face()


def test_a_scene_runs_with_another_robot():
    from tensegrity_roll.onboard.app.scene import load_scene

    scene = load_scene(None, "twelve-rod")
    assert scene.structure.name == "twelve-rod" and scene.goal == load_scene().goal


def test_dynamic_check_prints_the_sag_of_both_robots(capsys):
    from tensegrity_roll.tools.dynamic_check import main

    assert main(["--only", "sag", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"six-rod", "twelve-rod"}
    assert all(0 < figures["sag"]["com_drop_m"] < 0.05 and set(figures) == {"sag"} for figures in report.values())
