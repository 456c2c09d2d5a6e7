"""Landing that stays on the twelve-rod: the roll margin (`landing_hold.roll_margin`; on a triangle
landing face too), MGMC's `roll`, a policy's own release moment (`Policy.release`) in the library,
`tensegrity robustness` and the dynamic selection."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.landing_hold import roll_margin
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.physics.robust import ModelError
from tensegrity_roll.policies.library import PolicyLibrary, load_library, load_shipped_library
from tensegrity_roll.policies.policy import PolicyError
from tensegrity_roll.tools.build_libraries import _distinct, greedy_policy, meets_landing, with_releases
from tensegrity_roll.tools.mgmc import MgmcSettings, score_chunk


@pytest.fixture(scope="module")
def pd_robust(twelve_rod):
    """The twelve-rod PD greedy with the robust objective (the shipped PD, 85 % at the controller's
    commit release, 100 % held to the strike: docs/results/robust-steps.md)."""
    found = greedy_policy(twelve_rod, "PD", True, ModelError())
    base = stability.face_index(twelve_rod, [16, 22, 20, 18])  # where the shipped one was measured
    mapped = PolicyLibrary(twelve_rod, [found]).find("PD", base, (22, 20))
    assert mapped is not None
    return mapped


def _row(structure, policy):
    return np.array([stability.step_table(structure).find(policy.base, *policy.axis)])


def _rise(shape, com, nodes):
    """Distance of the centre of mass from the line through two nodes (cross product), or from one node."""
    if len(nodes) == 1:
        return float(np.linalg.norm(com - shape[nodes[0]]))
    p, q = shape[nodes[0]], shape[nodes[1]]
    return float(np.linalg.norm(np.cross(com - p, q - p)) / np.linalg.norm(q - p))


def test_roll_margin_is_the_far_sides_height_less_the_rotation_edges(twelve_rod, pd_robust):
    shapes = relax(twelve_rod, np.stack([twelve_rod.d_neutral, pd_robust.lengths])).positions
    rows = np.repeat(_row(twelve_rod, pd_robust), 2)
    margin = roll_margin(twelve_rod, shapes, rows)
    far = [n for n in twelve_rod.faces[pd_robust.landing].nodes if n not in pd_robust.axis]
    for k in range(2):
        com = stability.centre_of_mass(twelve_rod, shapes[k : k + 1])[0]
        expected = _rise(shapes[k], com, far) - _rise(shapes[k], com, list(pd_robust.axis))
        assert margin[k] == pytest.approx(expected, abs=1e-12)
    assert margin[0] == pytest.approx(0.0, abs=1e-6)  # the neutral: as high over the far edge as over the pivot
    # m: measured +0.0064 — the held PD shape stretches its landing face. A quadrilateral's far side is its
    # opposite edge, which the session-6 triangle fix leaves: re-measured +0.0064 after it.
    assert margin[1] > 0.005


def test_a_triangle_rolls_on_over_the_nearer_edge_through_its_far_node(six_rod):
    """A triangle landing face a-b-c (every six-rod face) rolls on over a-c or b-c: its far side is the
    nearer of those lines, never farther than node c (which lies on both). The six-rod's neutral is
    symmetric about its centre of mass: tipped over a closed face's edge onto an open face (CO), it
    is as high over the open face's other closed-open edge as over the pivot — margin 0 where the
    distance from node c made it +0.059 m (measured); over an open-open edge (OO) the other two edges
    are closed-open ones, nearer: −0.021 m (it was +0.038 m)."""
    shape = relax(six_rod).positions[0]
    com = stability.centre_of_mass(six_rod, shape[None])[0]
    table = stability.step_table(six_rod)
    for step, expected in (("CO", 0.0), ("OO", -0.021)):
        row = stability.step_choice(six_rod, step).rows[:1]
        a, b = int(table.a[row[0]]), int(table.b[row[0]])
        (c,) = [n for n in six_rod.faces[int(table.neighbour[row[0]])].nodes if n not in (a, b)]
        margin = roll_margin(six_rod, shape[None], row)[0]
        pivot = _rise(shape, com, [a, b])
        assert margin == pytest.approx(min(_rise(shape, com, [a, c]), _rise(shape, com, [b, c])) - pivot, abs=1e-12)
        assert margin == pytest.approx(expected, abs=5e-4)
        assert _rise(shape, com, [c]) - pivot > margin + 0.03  # the old figure, from node c
    held = load_shipped_library(six_rod).policies  # deformed shapes: the nearer edge still counts, never node c
    rows = np.concatenate([_row(six_rod, p) for p in held])
    shapes = relax(six_rod, np.array([p.lengths for p in held])).positions
    for k, margin in enumerate(roll_margin(six_rod, shapes, rows)):
        a, b = int(table.a[rows[k]]), int(table.b[rows[k]])
        (c,) = [n for n in six_rod.faces[held[k].landing].nodes if n not in (a, b)]
        com = stability.centre_of_mass(six_rod, shapes[k : k + 1])[0]
        across = min(_rise(shapes[k], com, [a, c]), _rise(shapes[k], com, [b, c]))
        assert margin == pytest.approx(across - _rise(shapes[k], com, [a, b]), abs=1e-12)
        assert across < _rise(shapes[k], com, [c])


def test_the_twelve_rods_steps_land_on_quadrilaterals_only(twelve_rod):
    """Why its roll-margin searches (the shipped DP and TD MGMC) are unchanged by the triangle fix:
    the landing face of every PD, DP and TD step is a quadrilateral (its 8 triangles are bases only)."""
    table = stability.step_table(twelve_rod)
    rows = np.concatenate([stability.step_choice(twelve_rod, step.name).rows for step in twelve_rod.step_types])
    faces = table.landing_face[rows]
    assert {len(twelve_rod.faces[f].nodes) for f in faces[faces >= 0]} == {4}


def test_the_plain_dp_step_rolls_on_and_mgmc_scores_the_roll_margin(twelve_rod):
    plain = greedy_policy(twelve_rod, "DP", True)
    assert roll_margin(twelve_rod, relax(twelve_rod, np.array(plain.lengths)).positions,
                       _row(twelve_rod, plain))[0] < -0.02  # fmt: skip  # m: measured −0.046, it rolls on
    settings = MgmcSettings(roll=0.0)
    score = settings.score(np.array([-0.03, -0.01, 0.01]), np.zeros(3), rolled=np.array([-0.004, 0.002, np.inf]))
    assert score[0] == pytest.approx(0.004) and score[1] == -0.01 and score[2] == 0.01
    assert settings.as_dict()["roll"] == 0.0
    start = relax(twelve_rod).positions[0]
    choice = stability.step_choice(twelve_rod, "DP")
    lengths = np.stack([twelve_rod.d_neutral, plain.lengths])
    h, rows, _, positions, held, rolled = score_chunk(twelve_rod, lengths, start, choice, [], 1e-6, roll=True)
    assert h[0] > 0 >= h[1] and np.isinf(rolled[0]) and np.all(np.isinf(held))  # the neutral does not tip
    assert rolled[1] == pytest.approx(roll_margin(twelve_rod, positions[1:], rows[1:])[0])


def test_a_policy_keeps_its_release_moment_in_the_library(twelve_rod, pd_robust, tmp_path):
    strike = replace(pd_robust, release="strike")
    path = tmp_path / "twelve-rod.yaml"
    PolicyLibrary(twelve_rod, [strike, pd_robust]).save(path)
    loaded = load_library(path, twelve_rod).policies
    assert [p.release for p in loaded] == ["strike", None]
    assert "release" not in PolicyLibrary(twelve_rod, [pd_robust]).to_dict()["policies"][0]
    text = path.read_text().replace("release: strike", "release: later")
    path.write_text(text)
    with pytest.raises(PolicyError, match="not a release moment"):
        load_library(path, twelve_rod)


def test_the_selection_tries_each_release_and_keeps_one_of_each_policy(twelve_rod, pd_robust):
    tried = with_releases([pd_robust], ["commit", "strike"])
    assert [p.release for p in tried] == ["commit", "strike"] and with_releases([pd_robust], []) == [pd_robust]
    assert _distinct(tried) == tried[:1]
    assert meets_landing(twelve_rod, pd_robust, roll=None)
    assert meets_landing(twelve_rod, pd_robust, roll=0.005)  # m: +0.0064 (a quadrilateral landing: unchanged)
    assert not meets_landing(twelve_rod, pd_robust, roll=0.01)


def test_held_to_the_strike_the_pd_step_lands_where_the_commit_release_rolls_on(twelve_rod, pd_robust):
    """One draw of the success sweep (seed 0, trial 2: full deformation) in the dynamic world."""
    from tensegrity_roll.tools.robustness import Sweep, draw, execute, moment, trial_seed

    trial = draw(twelve_rod, pd_robust, Sweep(fraction=(1.0, 1.0)), np.random.default_rng(trial_seed(0, 0, 2)))
    assert moment(pd_robust) == "commit" and moment(replace(pd_robust, release="strike")) == "strike"
    assert moment(replace(pd_robust, release="strike"), "tip") == "tip"
    rolled = execute(twelve_rod, pd_robust, trial)
    held = execute(twelve_rod, replace(pd_robust, release="strike"), trial)
    assert rolled["outcome"] == "over_roll" and rolled["reached_planned"]
    assert held["outcome"] == "success" and held["face"] == pd_robust.landing
    assert held["released_at"] > rolled["released_at"]


def test_the_controller_releases_a_step_at_its_policys_own_moment(twelve_rod, pd_robust):
    from types import SimpleNamespace

    from tensegrity_roll.onboard.autonomy.controller import Controller, ControllerConfig

    controller = Controller(twelve_rod, PolicyLibrary(twelve_rod, [pd_robust]), None, None, None, pd_robust.base,
                            ControllerConfig(release="tip"))  # fmt: skip
    assert controller._release_moment() == "tip"  # no step: the controller's
    controller._step = SimpleNamespace(policy=pd_robust)
    assert controller._release_moment() == "tip"
    controller._step = SimpleNamespace(policy=replace(pd_robust, release="strike"))
    assert controller._release_moment() == "strike"
