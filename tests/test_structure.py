"""Robot files: validation errors name the field; the shipped robots match the paper."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.onboard.model.robot_files import load_robot, shipped_robots
from tensegrity_roll.onboard.model.structure import StructureError, structure_from_dict

SIX_ROD_PAPER = [
    (1, 5), (1, 6), (1, 9), (1, 11), (2, 7), (2, 8), (2, 9), (2, 11), (3, 5), (3, 6), (3, 10),
    (3, 12), (4, 7), (4, 8), (4, 10), (4, 12), (5, 9), (5, 10), (6, 11), (6, 12), (7, 9), (7, 10),
    (8, 11), (8, 12),
]  # fmt: skip
TWELVE_MIRROR_PAPER = [(1, 7), (2, 8), (3, 5), (4, 6), (9, 10), (11, 12), (13, 14), (15, 16),
                       (17, 19), (18, 20), (21, 23), (22, 24)]  # fmt: skip


def test_shipped_robots_are_listed():
    assert {"six-rod", "twelve-rod", "six-rod-bench"} <= set(shipped_robots())


def test_six_rod_matches_paper(six_rod):
    assert (six_rod.n_nodes, six_rod.n_rods, six_rod.n_cables) == (12, 6, 24)
    assert {tuple(sorted(c)) for c in six_rod.cables.tolist()} == {(a - 1, b - 1) for a, b in SIX_ROD_PAPER}
    assert six_rod.rods.tolist() == [[2 * r, 2 * r + 1] for r in range(6)]
    assert np.allclose(six_rod.rod_lengths, 0.65)
    assert np.all(six_rod.springs_per_cable == 2) and np.allclose(six_rod.stiffness, 1193)
    kinds = [f.kind for f in six_rod.faces]
    assert kinds.count("closed") == 8 and kinds.count("open") == 12
    assert np.isclose(six_rod.masses.sum(), 2.7)


def test_open_triangles_have_exactly_two_cable_edges(six_rod):
    cables = {frozenset(c) for c in six_rod.cables.tolist()}
    for face in six_rod.faces:
        on_cables = sum(frozenset(e) in cables for e in face.edges())
        assert on_cables == (3 if face.kind == "closed" else 2)


def test_twelve_rod_matches_paper(twelve_rod):
    assert (twelve_rod.n_nodes, twelve_rod.n_rods, twelve_rod.n_cables) == (24, 12, 48)
    kinds = [f.kind for f in twelve_rod.faces]
    assert (kinds.count("triangle"), kinds.count("perpendicular"), kinds.count("diagonal")) == (8, 6, 12)
    faces = {frozenset(f.nodes): f.kind for f in twelve_rod.faces}
    assert faces[frozenset({1, 3, 5, 7})] == "perpendicular"  # paper (2,4,6,8)
    assert faces[frozenset({1, 7, 20, 22})] == "diagonal"  # paper (2,8,21,23)
    mirror = twelve_rod.mirror
    for a, b in TWELVE_MIRROR_PAPER:
        assert mirror[a - 1] == b - 1 and mirror[b - 1] == a - 1


def test_paper_twelve_rod_policy_cables_exist(twelve_rod):
    for a, b in [(4, 24), (6, 22), (1, 17), (7, 19), (2, 23), (8, 21), (2, 11), (8, 12), (13, 24), (14, 22)]:
        twelve_rod.cable_index(a - 1, b - 1)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["cables"].append([0, 99]), "unknown node 99"),
        (lambda d: d["cables"].append(list(d["cables"][0])), "duplicate cable"),
        (lambda d: d["cables"].append([0, 1]), "joined by a rod"),
        (lambda d: d["cable_defaults"].update(stiffness=0), "stiffness: must be positive"),
        (lambda d: d["cable_defaults"].update(d_min=0.4), "greater than d_max"),
        (lambda d: d["faces"].append({"nodes": [0, 3, 4], "kind": "closed"}), "not a cycle"),
        (lambda d: d["nodes"][0].pop("position"), "nodes[0]: missing field 'position'"),
        (lambda d: d["rods"].append([0, 2]), "already belongs to rod"),
        (lambda d: d["step_types"].update(XX={"base": "round", "landing": "open"}), "no face has kind"),
        (lambda d: d["nodes"][3].update(position=[0, "a", 0]), "nodes[3].position"),
        (lambda d: d["rods"][0].update(length=0.5), "length says"),
    ],
)
def test_invalid_robot_files_name_the_problem(six_rod_dict, mutate, message):
    mutate(six_rod_dict)
    with pytest.raises(StructureError, match=message.replace("[", r"\[").replace("]", r"\]")):
        structure_from_dict(six_rod_dict)


def test_unknown_robot_is_a_clear_error():
    with pytest.raises(StructureError, match="unknown robot 'seven-rod'"):
        load_robot("seven-rod")


def test_definition_hash_tracks_mechanics(six_rod_dict):
    first = structure_from_dict(six_rod_dict).definition_hash()
    six_rod_dict["description"] = "changed text only"
    assert structure_from_dict(six_rod_dict).definition_hash() == first
    six_rod_dict["cable_defaults"]["stiffness"] = 1000.0
    assert structure_from_dict(six_rod_dict).definition_hash() != first
