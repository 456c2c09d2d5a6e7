"""Gravity and the ground (onboard/physics/ground.py): the switch off changes nothing, on it rests
the robot on the plane, and its resting shape is the dynamic world's settled one."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.onboard.physics import ground, stability
from tensegrity_roll.onboard.physics.equilibrium import RelaxInputError
from tensegrity_roll.onboard.physics.relax import relax

# The dynamic world (MuJoCo) settles the neutral robot on its base; the resting shape of
# `ground.settle` must match it. Measured (docs/results/gravity.md): cable lengths within 3.6 µm
# (six-rod) and 0.4 µm (twelve-rod) of a sag of 10.1 mm and 1.1 mm; centre-of-mass height within
# 6 µm and 0.4 µm. The tolerance, 50 µm, is 0.5 % (six-rod) and 5 % (twelve-rod) of the sag the
# model has to predict and ~6× the largest measured gap (MuJoCo's soft contact and its settling);
# without gravity the gaps are the whole sag, so the test fails then.
AGREEMENT = 5e-5  # m


def _cables(structure, positions):
    ends = positions[..., structure.cables, :]
    return np.linalg.norm(ends[..., 1, :] - ends[..., 0, :], axis=-1)


def _first_base(structure):
    return next(f for f, face in enumerate(structure.faces) if face.kind == structure.step_types[0].base)


@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_resting_shape_matches_the_dynamic_world(robot, request):
    dynamic = pytest.importorskip("tensegrity_roll.hal.world.dynamic")
    structure = request.getfixturevalue(robot)
    world = dynamic.DynamicRobot(structure, config=dynamic.DynamicConfig(presettle=0.0, cable_damping=30.0))
    world.advance(8.0)
    settled = world.world_positions()
    free = relax(structure)
    grounded = ground.settle(structure, free, world.base).equilibrium
    assert grounded.status == ["converged"]
    ours = grounded.positions[0]
    sag = np.abs(_cables(structure, ours) - _cables(structure, free.positions[0])).max()
    assert sag > 10 * AGREEMENT  # the model predicts a sag at all
    assert np.abs(_cables(structure, ours) - world.cable_lengths()).max() <= AGREEMENT
    base = list(structure.faces[world.base].nodes)
    com = stability.centre_of_mass(structure, np.stack([ours, settled]))
    heights = com[:, 2] - np.array([ours[base, 2].mean(), settled[base, 2].mean()])
    assert abs(heights[0] - heights[1]) <= AGREEMENT
    from tensegrity_roll.onboard.physics.pose import align_shape

    assert np.linalg.norm(align_shape(ours, settled) - settled, axis=1).max() <= 2 * AGREEMENT


@pytest.mark.parametrize("friction", ground.FRICTION)
def test_the_robot_rests_on_the_plane_under_its_weight(six_rod, friction):
    structure = six_rod
    lengths = np.tile(structure.d_neutral, (3, 1))
    lengths[1, [0, 5]] = structure.d_min[[0, 5]]
    lengths[2, 3] = structure.d_min[3]
    free = relax(structure, lengths)
    base = _first_base(structure)
    result = ground.settle(structure, free, base, ground.Gravity(friction=friction))
    shape = result.equilibrium
    assert shape.status == ["converged"] * 3
    assert shape.positions[..., 2].min() >= -1e-12
    weight = structure.masses.sum() * ground.GRAVITY
    assert np.allclose(result.reactions.sum(axis=1), weight, rtol=1e-6)
    assert result.contact[:, list(structure.faces[base].nodes)].all()
    assert np.abs(shape.positions[:, list(structure.faces[base].nodes), 2]).max() == 0.0
    assert shape.rod_length_error.max() < 1e-9
    rows = np.flatnonzero(stability.step_table(structure).base == base)
    h_free = stability.heuristic(structure, free.positions, rows)
    h_grounded = stability.heuristic(structure, shape.positions, rows)
    assert np.abs(h_grounded - h_free)[1:].max() > 5e-4  # the weight moves a deformed robot's centre of mass


def test_batched_equals_single(twelve_rod):
    structure = twelve_rod
    rng = np.random.default_rng(3)
    lengths = structure.d_neutral + rng.uniform(-0.01, 0.01, (4, structure.n_cables))
    free = relax(structure, lengths)
    bases = np.array([_first_base(structure)] * 2 + [stability.face_index(structure, (1, 7, 20, 22))] * 2)
    batch = ground.settle(structure, free, bases).equilibrium
    for b in range(4):
        one = ground.settle(structure, free.take([b]), bases[b]).equilibrium
        assert np.abs(one.positions[0] - batch.positions[b]).max() < 1e-9
        assert one.status[0] == batch.status[b]


def test_zero_gravity_is_the_free_shape_on_its_base(six_rod):
    free = relax(six_rod)
    shape = ground.settle(six_rod, free, 0, ground.Gravity(g=0.0)).equilibrium
    assert np.abs(_cables(six_rod, shape.positions) - free.cable_lengths).max() < 1e-9


def test_bad_input_is_a_clear_error(six_rod):
    free = relax(six_rod)
    masses = six_rod.masses.copy()
    masses[3] = -0.1
    with pytest.raises(RelaxInputError, match="negative"):
        ground.settle(six_rod, free, 0, masses=masses)
    masses[3] = np.nan
    with pytest.raises(RelaxInputError, match="finite"):
        ground.settle(six_rod, free, 0, masses=masses)
    with pytest.raises(RelaxInputError, match="gravity"):
        ground.settle(six_rod, free, 0, ground.Gravity(g=float("nan")))
    with pytest.raises(RelaxInputError, match="friction"):
        ground.settle(six_rod, free, 0, ground.Gravity(friction="glue"))
    with pytest.raises(RelaxInputError, match="base"):
        ground.settle(six_rod, free, 99)


def test_gravity_off_is_the_paper_model(six_rod):
    lengths = np.tile(six_rod.d_neutral, (2, 1))
    lengths[1, :4] = six_rod.d_min[:4]
    free = relax(six_rod, lengths)
    choice = stability.step_choice(six_rod, "CO")
    h, rows, shapes = ground.best_step(six_rod, free, choice, None)
    expected_h, expected_rows = stability.best_step(six_rod, free.positions, choice)
    assert shapes is free
    assert np.array_equal(h, expected_h) and np.array_equal(rows, expected_rows)


def test_searches_judge_h_on_the_ground(six_rod):
    from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
    from tensegrity_roll.onboard.search.recompute import recompute
    from tensegrity_roll.policies.verify import verify_policy

    table = stability.step_table(six_rod)
    row = int(table.select("open", "closed")[0])
    base, edge = int(table.base[row]), (int(table.a[row]), int(table.b[row]))
    choice = stability.step_choice(six_rod, None, base, edge)
    result = greedy_search(six_rod, choice, GreedySettings(gravity=ground.Gravity()))
    assert result.status == "found" and result.gravity
    free = relax(six_rod, result.lengths)
    grounded = ground.settle(six_rod, free, base).equilibrium
    h = stability.effective_heuristic(six_rod, grounded.positions, np.array([row]))[0, 0]
    assert abs(h - result.heuristic) < 1e-6  # the search's h is the grounded shape's
    outcome = recompute(six_rod, None, base=base, edge=edge, broken=[], gravity=ground.Gravity(), budget=5.0)
    assert outcome.ok and verify_policy(six_rod, outcome.policy, gravity=ground.Gravity()).ok


def test_relax_cli_rests_the_robot_on_the_ground(six_rod):
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent

    def tensegrity(*args):
        return subprocess.run([sys.executable, "-m", "tensegrity_roll.onboard", *args], cwd=root,
                              capture_output=True, text=True, timeout=300)  # fmt: skip

    data = json.loads(tensegrity("relax", "six-rod", "--gravity", "--json").stdout)
    assert data["gravity"] and data["status"] == "converged"
    assert abs(sum(data["reactions"]) - six_rod.masses.sum() * ground.GRAVITY) < 1e-4
    assert min(p[2] for p in data["positions"]) >= -1e-12
    bad = tensegrity("relax", "six-rod", "--gravity", "--base", "1,2")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "not a face" in bad.stderr


def test_tradeoff_gravity_rows(six_rod):
    from tensegrity_roll.tools.tradeoff import _gravity_rows, recommend

    rows = _gravity_rows(six_rod, "CO", 1)
    paper, loose, tight = rows
    assert paper["length_error"] > 1e-3  # the sag the paper's model leaves out
    assert tight["length_error"] < 1e-8 and loose["length_error"] < 1e-6
    assert tight["converged"] == 1.0 and tight["seconds"] > 0
    assert recommend(rows)["onboard_relax"] is None  # gravity rows are not the paper model's settings
