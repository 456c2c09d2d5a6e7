"""Landing that stays (`onboard/physics/landing_hold.py`) and its hooks in greedy and MGMC."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.onboard.physics import ground, pose, stability
from tensegrity_roll.onboard.physics.landing_hold import HOLD_GRAVITY, hold_margin, holds
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
from tensegrity_roll.tools.mgmc import MgmcSettings, score_chunk


def _by_rotation(structure, shape, face):
    """The smallest edge distance of the centre of mass on `face`, computed another way: turn the
    shape so the face's outward normal points down (pose.align), project vertically, 2-D distances."""
    nodes = list(structure.faces[face].nodes)
    normal = np.cross(shape[nodes[1]] - shape[nodes[0]], shape[nodes[2]] - shape[nodes[0]])
    normal /= np.linalg.norm(normal)
    centre = stability.centre_of_mass(structure, shape[None])[0]
    if normal @ (shape[nodes[0]] - centre) < 0:
        normal = -normal
    turned = shape @ pose.align(normal, np.array([0.0, 0, -1])).T
    com = stability.centre_of_mass(structure, turned[None])[0][:2]
    corners = turned[nodes][:, :2]
    inside = corners.mean(axis=0)
    distances = []
    for k in range(len(nodes)):
        p, q = corners[k], corners[(k + 1) % len(nodes)]
        edge = (q - p) / np.linalg.norm(q - p)
        across = np.array([-edge[1], edge[0]])
        if across @ (inside - p) < 0:
            across = -across
        distances.append(across @ (com - p))
    return min(distances)


@pytest.fixture(scope="module")
def co_plain(six_rod):
    return greedy_search(six_rod, stability.step_choice(six_rod, "CO"), GreedySettings())


def test_hold_margin_is_the_com_inside_the_landing_face_turned_onto_the_ground(six_rod, co_plain):
    shapes = relax(six_rod, np.stack([six_rod.d_neutral, co_plain.lengths]))
    rows = np.array([co_plain.row, co_plain.row])
    margin = hold_margin(six_rod, shapes, rows)
    for k in range(2):
        face = int(stability.landing(six_rod, shapes.positions[k : k + 1], rows[:1]).face[0, 0])
        assert face == co_plain.landing
        assert margin[k] == pytest.approx(_by_rotation(six_rod, shapes.positions[k], face), abs=1e-9)
    assert 0 < margin[1] < margin[0]  # the deformation brings the centre of mass nearer an edge


def test_under_weight_the_held_shape_sags_toward_the_edge(six_rod, co_plain):
    shape = relax(six_rod, co_plain.lengths)
    free, weighed = (hold_margin(six_rod, shape, np.array([co_plain.row]), g)[0] for g in (None, HOLD_GRAVITY))
    assert weighed < free - 0.005  # m: measured 0.043 against 0.057
    lighter = hold_margin(six_rod, shape, np.array([co_plain.row]), ground.Gravity(g=1.0))[0]
    assert weighed < lighter < free


def test_greedy_with_a_hold_finds_a_co_step_that_rests_on_its_landing_face(six_rod, co_plain):
    choice = stability.step_choice(six_rod, "CO")
    held = greedy_search(six_rod, choice, GreedySettings(hold=0.06))
    assert held.ok and held.heuristic <= 0 and held.landing == co_plain.landing
    margins = hold_margin(six_rod, relax(six_rod, np.stack([co_plain.lengths, held.lengths])),
                          np.array([co_plain.row, held.row]), HOLD_GRAVITY)  # fmt: skip
    assert margins[0] < 0.06 <= margins[1]  # the plain search's goal would not have been accepted
    assert not holds(six_rod, co_plain.equilibrium, np.array([co_plain.row]), 0.06)[0]
    assert holds(six_rod, held.equilibrium, np.array([held.row]), 0.06)[0]
    assert GreedySettings(hold=0.06).as_dict()["hold"] == 0.06


def test_mgmc_ranks_a_tipping_sample_that_does_not_hold_after_those_that_do(six_rod, co_plain):
    settings = MgmcSettings(hold=0.06)
    score = settings.score(np.array([-0.02, -0.01, 0.01]), np.zeros(3), np.array([0.05, 0.07, np.inf]))
    assert score[1] == -0.01 and score[0] == pytest.approx(0.01) and score[2] == 0.01
    choice = stability.step_choice(six_rod, "CO")
    start = relax(six_rod).positions[0]
    lengths = np.stack([six_rod.d_neutral, co_plain.lengths])
    h, rows, _, _, held, _ = score_chunk(six_rod, lengths, start, choice, [], 1e-6, hold=True)
    assert h[0] > 0 and held[0] == np.inf  # not a tip: no hold computed
    expected = hold_margin(six_rod, relax(six_rod, co_plain.lengths), rows[1:], HOLD_GRAVITY)[0]
    assert h[1] <= 0 and held[1] == pytest.approx(expected, abs=1e-6)


def test_in_the_dynamic_world_the_held_co_step_lands_where_the_plain_one_rolls_on(six_rod):
    """One draw of the success sweep (full deformation), the same for both policies: the plain
    greedy CO step reaches its open face and rolls on, the one searched with a hold stays. (Over
    draws 0–11 the plain step lands in 7, the held one in 10; draw 7 is one where they differ.)"""
    from tensegrity_roll.tools.build_libraries import greedy_policy
    from tensegrity_roll.tools.robustness import Sweep, draw, execute

    sweep = Sweep(fraction=(1.0, 1.0))
    plain, held = greedy_policy(six_rod, "CO", False), greedy_policy(six_rod, "CO", False, hold=0.06)
    assert plain.landing == held.landing and held.settings["hold"] == 0.06
    rolled = execute(six_rod, plain, draw(six_rod, plain, sweep, np.random.default_rng(7)))
    stayed = execute(six_rod, held, draw(six_rod, held, sweep, np.random.default_rng(7)))
    assert rolled["outcome"] == "over_roll" and rolled["reached_planned"]
    assert stayed["outcome"] == "success" and stayed["face"] == held.landing


def test_a_hold_candidate_that_misses_its_hold_is_not_a_candidate(six_rod):
    from tensegrity_roll.tools.build_libraries import greedy_policy, meets_landing

    held = greedy_policy(six_rod, "CO", False, hold=0.06)  # hold margin +0.061 m under weight
    assert meets_landing(six_rod, held, None) and meets_landing(six_rod, held, hold=0.06)
    assert not meets_landing(six_rod, held, hold=0.07)


def test_the_six_rod_library_answers_every_step_with_a_policy_measured_to_land(six_rod):
    from tensegrity_roll.policies.library import DYNAMIC_SUCCESS, load_shipped_library

    library = load_shipped_library(six_rod)
    table = stability.step_table(six_rod)
    answered = 0
    for step in six_rod.step_types:
        for row in stability.step_choice(six_rod, step.name).rows:
            found = library.find(step.name, int(table.base[row]), (int(table.a[row]), int(table.b[row])))
            if found is not None:
                answered += 1
                assert found.dynamic_success is not None and found.dynamic_success >= DYNAMIC_SUCCESS
    assert answered == 60  # every base and direction of CO, OC and OO (`tensegrity policy check six-rod`)
