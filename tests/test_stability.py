"""The heuristic h, GCoM and landing on hand-computable shapes and on the neutral shapes."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.onboard.model.structure import structure_from_dict
from tensegrity_roll.onboard.physics import stability


def prism(com_offset: float, top_shift: float = 0.0):
    """A triangular prism of 3 vertical rods (a hand-checkable structure) with a heavy node."""
    base = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    nodes = [{"position": [x, y, 0.0], "mass": 1.0} for x, y in base]
    nodes += [{"position": [x + top_shift, y, 1.0], "mass": 1.0} for x, y in base]
    nodes[3]["mass"] = 1.0 + com_offset
    rods = [[0, 3], [1, 4], [2, 5]]
    cables = [[0, 1], [1, 2], [2, 0], [3, 4], [4, 5], [5, 3], [0, 4], [1, 5], [2, 3]]
    return structure_from_dict({
        "name": "prism", "nodes": nodes, "rods": rods, "cables": cables,
        "cable_defaults": {"springs": 1, "stiffness": 100, "rest_length": 0.1, "d_min": 0.1, "d_max": 1,
                           "d_neutral": 0.5},
        "faces": [{"nodes": [0, 1, 2], "kind": "closed"}, {"nodes": [3, 4, 5], "kind": "closed"},
                  {"nodes": [0, 1, 4, 3], "kind": "side"}],
    })  # fmt: skip


def test_heuristic_on_a_hand_computable_shape():
    structure = prism(0.0)
    positions = structure.positions[None]
    row = stability.step_table(structure).find(0, 0, 1)
    # centre of mass (1/3, 1/3, 1/2) -> GCoM (1/3, 1/3, 0); edge 0-1 is the x axis: h = 1/3
    assert np.isclose(stability.heuristic(structure, positions, np.array([row]))[0, 0], 1 / 3)
    assert np.allclose(stability.gcom(structure, positions, np.array([row]))[0, 0], [1 / 3, 1 / 3, 0])
    hyp = stability.step_table(structure).find(0, 1, 2)
    assert np.isclose(stability.heuristic(structure, positions, np.array([hyp]))[0, 0],
                      (1 - 2 / 3) / np.sqrt(2))  # fmt: skip


def test_heuristic_projects_along_a_tilted_gravity():
    """Gravity (0, -0.5, -1)/|…| in the shape's frame: the centre of mass (1/3, 1/3, 1/2) falls on
    the base plane at (1/3, 1/3 - 0.5 * 0.5, 0), so h over edge 0-1 (the x axis) is 1/12, not 1/3."""
    structure = prism(0.0)
    positions = structure.positions[None]
    row = np.array([stability.step_table(structure).find(0, 0, 1)])
    gravity = np.array([[0.0, -0.5, -1.0]]) / np.sqrt(1.25)
    assert np.isclose(stability.heuristic(structure, positions, row, gravity=gravity)[0, 0], 1 / 12)
    assert np.allclose(stability.gcom(structure, positions, row, gravity)[0, 0], [1 / 3, 1 / 12, 0])
    straight = np.array([[0.0, 0.0, -1.0]])
    assert np.isclose(stability.heuristic(structure, positions, row, gravity=straight)[0, 0], 1 / 3)
    moved = positions + np.array([0.3, -0.2, 0.7])  # the same shape elsewhere: the same h
    assert np.isclose(stability.heuristic(structure, moved, row, gravity=gravity)[0, 0], 1 / 12)


def test_heuristic_sign_turns_negative_outside():
    structure = prism(0.0, top_shift=0.0)
    positions = structure.positions.copy()
    positions[3:, 1] -= 2.0  # lean the top far past the edge 0-1 (y = 0)
    row = stability.step_table(structure).find(0, 0, 1)
    assert stability.heuristic(structure, positions[None], np.array([row]))[0, 0] < 0


def test_landing_over_an_edge_finds_the_side_face():
    structure = prism(0.0)
    row = stability.step_table(structure).find(0, 0, 1)
    landed = stability.landing(structure, structure.positions[None], np.array([row]))
    assert landed.face[0, 0] == 2
    assert np.isclose(landed.angle[0, 0], np.pi / 2)  # the side face is square to the base


@pytest.mark.parametrize("neutral", ["six_neutral", "twelve_neutral"])
def test_every_polygon_of_the_neutral_shape_holds(neutral, request):
    result = request.getfixturevalue(neutral)
    structure = request.getfixturevalue(neutral.replace("neutral", "rod"))
    rows = np.arange(stability.step_table(structure).base.size)
    assert stability.heuristic(structure, result.positions, rows).min() > 0.04


def test_neutral_landing_matches_the_face_topology(six_rod, six_neutral):
    table = stability.step_table(six_rod)
    rows = np.arange(table.base.size)
    landed = stability.landing(six_rod, six_neutral.positions, rows)
    assert np.array_equal(landed.face[0], table.neighbour)


def test_step_types_select_the_right_edges(six_rod, twelve_rod):
    assert stability.step_choice(six_rod, "CO").rows.size == 24
    assert stability.step_choice(six_rod, "OC").rows.size == 24
    assert stability.step_choice(six_rod, "OO").rows.size == 12
    assert stability.step_choice(twelve_rod, "PD").rows.size == 24
    assert stability.step_choice(twelve_rod, "DP").rows.size == 24


def test_a_step_that_contradicts_its_type_is_rejected(six_rod):
    closed = next(f for f, face in enumerate(six_rod.faces) if face.kind == "closed")
    a, b = six_rod.faces[closed].nodes[:2]
    with pytest.raises(ValueError, match=r"OC goes from an open face to a closed one; the base [0-9,]+ is closed"):
        stability.step_choice(six_rod, "OC", closed, (a, b))


def test_non_planar_quad_rests_on_its_supporting_triangle(twelve_rod, twelve_neutral):
    positions = twelve_neutral.positions.copy()
    face = stability.face_index(twelve_rod, [1, 3, 5, 7])
    positions[0, 5] += 0.02 * np.array([1.0, 0, 0])  # lift node 5 off the plane (outward x is -)
    table = stability.step_table(twelve_rod)
    row = table.find(face, 1, 3)
    frame = stability.support(twelve_rod, positions, np.array([row]))
    centroid = positions[0].mean(0)
    for node in (1, 3, 5, 7):  # every node of the quad on the body side of (or on) the plane
        assert (positions[0, node] - frame.origin[0, 0]) @ frame.down[0, 0] <= 1e-12
    assert (centroid - frame.origin[0, 0]) @ frame.down[0, 0] < 0


def test_a_non_planar_quad_rests_on_the_facet_holding_the_centre_of_mass(twelve_rod, twelve_neutral):
    positions = twelve_neutral.positions.copy()
    face = stability.face_index(twelve_rod, [1, 3, 5, 7])
    positions[0, 5] += 0.03 * np.array([1.0, 0, 0])  # fold the quad along a diagonal
    table = stability.step_table(twelve_rod)
    rows = np.flatnonzero(table.base == face)
    on_fourth = stability.support(twelve_rod, positions, rows).on_fourth[0]
    facets = [frozenset((table.a[r], table.b[r], table.fourth[r] if f else table.third[r]))
              for r, f in zip(rows, on_fourth, strict=False)]  # fmt: skip
    first = rows[[f == facets[0] for f in facets]]  # the two edges of one facet, the other two on the other
    assert first.size == 2 and len(set(facets)) == 2
    corner = positions[0, next(iter({table.a[first[0]], table.b[first[0]]} & {table.a[first[1]], table.b[first[1]]}))]
    centre = positions[0, [1, 3, 5, 7]].mean(axis=0)
    for weight, on_first in ((0.6, True), (-0.6, False)):  # CoM toward, then away from the first facet
        com = (positions[0].mean(axis=0) + weight * (corner - centre))[None]
        margin = stability.resting(twelve_rod, positions, rows, com=com).margin[0]
        assert np.all((margin[np.isin(rows, first)] >= 0) == on_first)
        assert np.all((margin[~np.isin(rows, first)] >= 0) != on_first)
        # an edge off the resting facet is never a step, whatever its own h says
        effective = stability.effective_heuristic(twelve_rod, positions, rows, com=com)[0]
        assert np.all(effective[margin < 0] > 0)


@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_best_step_is_the_smallest_effective_h_among_the_steps_that_land_right(robot, request):
    """best_step judges landings best h first, only until one lands right: the same choice as
    masking every step's landing (the first row among equal h; +inf at the first row when none)."""
    structure = request.getfixturevalue(robot)
    rng = np.random.default_rng(3)
    shapes = structure.positions + rng.normal(scale=0.06, size=(60, structure.n_nodes, 3))
    skipped = 0
    for step in structure.step_types:
        choice = stability.step_choice(structure, step.name)
        effective = stability.effective_heuristic(structure, shapes, choice.rows)
        masked = np.where(stability.landing_ok(structure, shapes, choice), effective, np.inf)
        best = masked.argmin(axis=1)
        h, rows = stability.best_step(structure, shapes, choice)
        assert np.array_equal(h, masked[np.arange(len(shapes)), best]) and np.array_equal(rows, choice.rows[best])
        skipped += int(np.sum(effective.argmin(axis=1) != best))
    assert skipped > 0  # some shapes' best h lands on the wrong kind: later ranks were judged too
    nowhere = stability.StepChoice(choice.rows, "none", "no such kind")
    h, rows = stability.best_step(structure, shapes, nowhere)
    assert np.all(h == np.inf) and np.all(rows == choice.rows[0])
