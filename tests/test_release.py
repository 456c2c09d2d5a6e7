"""The release rule (onboard/autonomy/release.py) and the lookup's preference for measured landings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from tensegrity_roll.onboard.autonomy.controller import Controller, ControllerConfig
from tensegrity_roll.onboard.autonomy.release import EdgeCrossing
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.physics import pose
from tensegrity_roll.policies.library import DYNAMIC_SUCCESS, PolicyLibrary, load_shipped_library, preference


def _rolled_down(structure, shape, policy, angle):
    """Gravity (body frame) after turning the robot `angle` rad about its rotation edge from the base."""
    a, b = shape[policy.axis[0]], shape[policy.axis[1]]
    down = pose.face_down(structure, shape, policy.base)
    landing = pose.face_down(structure, shape, policy.landing)
    edge = (b - a) / np.linalg.norm(b - a)
    sign = 1.0 if np.cross(edge, down) @ landing > 0 else -1.0  # turn gravity toward the landing face
    return pose.rotation(edge, sign * angle) @ down


def test_committed_only_once_the_neutral_com_is_past_the_edge(six_rod, six_neutral):
    shape = six_neutral.positions[0]
    for policy in load_shipped_library(six_rod).policies[:6]:
        crossing = EdgeCrossing(six_rod, shape, policy.axis, policy.landing)
        at_rest = crossing.past(pose.face_down(six_rod, shape, policy.base))
        assert at_rest < 0  # on its base the centre of mass is inside
        assert not crossing.committed(_rolled_down(six_rod, shape, policy, -at_rest - 0.02), 0.0)
        assert crossing.committed(_rolled_down(six_rod, shape, policy, -at_rest + 0.02), 0.0)
        assert not crossing.committed(None, 0.0)


def test_a_release_rule_the_controller_does_not_know_is_refused(six_rod):
    with pytest.raises(TensegrityError, match="release"):
        Controller(six_rod, load_shipped_library(six_rod), None, None, None, 0, ControllerConfig(release="never"))


def test_measured_landings_rank_first(six_rod):
    policy = load_shipped_library(six_rod).policies[0]
    robust = replace(policy, robust_heuristic=-0.05, dynamic_success=None)
    landed = replace(policy, robust_heuristic=0.01, dynamic_success=DYNAMIC_SUCCESS)
    rarely = replace(policy, robust_heuristic=-0.05, dynamic_success=0.5)
    assert preference(landed) < preference(robust) <= preference(rarely)
    library = PolicyLibrary(six_rod, [robust, landed])
    found = library.find(policy.step_type, policy.base, policy.axis)
    assert found is not None and found.dynamic_success == DYNAMIC_SUCCESS
    assert math.isclose(PolicyLibrary(six_rod, [landed]).to_dict()["policies"][0]["dynamic_success"], 0.95)
