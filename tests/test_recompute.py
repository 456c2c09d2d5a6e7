"""Onboard recompute after a cable breaks: never actuates it, verifies, caches, reports no-prestress."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.search.recompute import (
    CACHED,
    FOUND,
    NO_PRESTRESS,
    NOT_FEASIBLE,
    recompute,
    recompute_directions,
)
from tensegrity_roll.policies.library import PolicyLibrary, failure_key, load_library
from tensegrity_roll.policies.policy import PolicyError
from tensegrity_roll.policies.verify import verify_policy

# s of wall clock: more than a loaded machine needs (the searches here find in well under a second
# unloaded, and a search ends when it finds), so what they find does not depend on the load
BUDGET = 120.0


def test_recomputed_policy_never_actuates_the_broken_cable_and_verifies(six_rod):
    face = stability.face_index(six_rod, [0, 4, 8])
    broken = six_rod.cable_index(0, 8)
    outcome = recompute(six_rod, None, step_type="CO", base=face, edge=(0, 4), broken=[broken], budget=BUDGET)
    assert outcome.status == FOUND
    policy = outcome.policy
    assert broken not in policy.actuated(six_rod)
    assert policy.lengths[broken] == six_rod.d_neutral[broken]
    assert policy.broken == frozenset({broken})
    assert verify_policy(six_rod, policy).ok


def test_jammed_actuator_keeps_its_length(twelve_rod):
    jammed = {twelve_rod.cable_index(0, 2): 0.1}
    outcome = recompute(twelve_rod, None, step_type="PD", jammed=jammed, budget=BUDGET)
    assert outcome.status == FOUND
    assert outcome.policy.lengths[twelve_rod.cable_index(0, 2)] == 0.1
    assert twelve_rod.cable_index(0, 2) not in outcome.policy.actuated(twelve_rod)


def test_the_cache_is_used_on_the_second_request(tmp_path, six_rod):
    library = PolicyLibrary(six_rod)
    face = stability.face_index(six_rod, [0, 4, 8])
    broken = [six_rod.cable_index(0, 4)]
    first = recompute(six_rod, library, base=face, edge=(0, 4), broken=broken, budget=BUDGET)
    second = recompute(six_rod, library, base=face, edge=(0, 4), broken=broken)
    assert first.status == FOUND and second.status == CACHED
    assert second.evaluations == 1 and second.policy.lengths == first.policy.lengths
    path = tmp_path / "cache.yaml"
    library.save(path)
    reloaded = load_library(path, six_rod)
    assert reloaded.find("OO", face, (0, 4), failure_key(broken)) is not None  # 0-4 broken: the base is open


def test_a_closed_base_with_a_broken_edge_is_labelled_as_open(six_rod):
    face = stability.face_index(six_rod, [0, 4, 8])
    on_base = recompute(six_rod, None, base=face, edge=(0, 4), broken=[six_rod.cable_index(4, 8)], alternatives=False,
                        budget=BUDGET)  # fmt: skip
    elsewhere = recompute(six_rod, None, base=face, edge=(0, 4), broken=[six_rod.cable_index(2, 5)],
                          alternatives=False, budget=BUDGET)  # fmt: skip
    assert on_base.policy.step_type == "OO" and elsewhere.policy.step_type == "CO"


def test_cache_serves_a_symmetric_failure(six_rod):
    from tensegrity_roll.policies.symmetry import face_image, symmetry_group

    library = PolicyLibrary(six_rod)
    face = stability.face_index(six_rod, [0, 4, 8])
    broken = six_rod.cable_index(0, 4)
    recompute(six_rod, library, base=face, edge=(0, 4), broken=[broken], budget=BUDGET)
    g = symmetry_group(six_rod)[7]
    other = recompute(six_rod, library, base=face_image(six_rod, g, face), edge=g.map_nodes((0, 4)),
                      broken=[g.cables[broken]])  # fmt: skip
    assert other.status == CACHED and verify_policy(six_rod, other.policy).ok


def test_a_failure_that_removes_all_prestress_is_reported(six_rod):
    broken = [six_rod.cable_index(i, j) for i, j in ((0, 4), (0, 8), (4, 8), (0, 10), (0, 5))]
    outcome = recompute(six_rod, None, step_type="CO", broken=broken)
    assert outcome.status == NO_PRESTRESS and outcome.policy is None
    assert "mechanism" in outcome.reason and "no actuator moved alone" in outcome.reason


def test_a_mechanism_at_the_neutral_that_an_actuator_makes_rigid_is_recomputed(six_rod):
    """0-4 and 0-5 broken: a mechanism at the neutral lengths, rigid once a cable is shortened."""
    broken = [six_rod.cable_index(0, 4), six_rod.cable_index(0, 5)]
    assert relax(six_rod, six_rod.d_neutral, broken=broken).status[0] == "mechanism"
    outcome = recompute(six_rod, None, step_type="CO", broken=broken)
    assert outcome.status == FOUND and verify_policy(six_rod, outcome.policy).ok


def test_the_budget_is_respected_in_evaluations(six_rod):
    face = stability.face_index(six_rod, [0, 4, 8])
    outcome = recompute(six_rod, None, step_type="CO", base=face, edge=(0, 8), broken=[six_rod.cable_index(0, 4)],
                        max_evaluations=5, alternatives=True)  # fmt: skip
    assert outcome.status == NOT_FEASIBLE and outcome.policy is not None
    assert outcome.policy.heuristic > 0
    # the step itself used at most 5; each alternative at most its share (5 // alternatives)
    assert outcome.evaluations <= 5 + 5 * 4
    assert all(a["heuristic"] <= 0 for a in outcome.alternatives)


def test_idle_time_directions_are_all_cached(six_rod):
    library = PolicyLibrary(six_rod)
    face = stability.face_index(six_rod, [0, 4, 8])
    results = recompute_directions(six_rod, library, face, broken=[5])
    assert len(results) == 3
    found = [r for r in results if r.status == FOUND]
    assert len(library.policies) == len(found) and found
    assert all(np.isfinite(r.policy.heuristic) for r in results)


def test_recompute_and_the_planner_name_a_step_after_a_break_alike(six_rod):
    """A closed base one of whose edge cables broke is bounded on two sides only: open. The
    planner (which used to look the step up as CO) and recompute (asked for CO explicitly, or
    not) both take the name from `step_type_of`."""
    from tensegrity_roll.onboard.autonomy.planner import Planner, PlanRequest
    from tensegrity_roll.onboard.physics.relax import relax
    from tensegrity_roll.onboard.search.recompute import recompute, step_type_of

    broken = six_rod.cable_index(0, 4)  # an edge of the closed base (0, 4, 8)
    base = next(f for f, face in enumerate(six_rod.faces) if set(face.nodes) == {0, 4, 8})
    shape = relax(six_rod, broken=[broken]).positions[0]
    request = PlanRequest(base=base, world=shape, gcom=np.zeros(3), shape=shape, broken=frozenset({broken}),
                          jammed=(), skip=frozenset(), margins=(), blocked=frozenset())  # fmt: skip
    planner = Planner(six_rod, PolicyLibrary(six_rod), (3.0, 0.0), 1.0, False, 0.0, None)
    table = stability.step_table(six_rod)
    labels = {frozenset((int(table.a[row]), int(table.b[row]))): name for name, row in planner.candidates(request)}
    assert set(labels.values()) == {step_type_of(six_rod, table.find(base, 0, 8), [broken])} == {"OO"}
    for asked in ("CO", None):
        outcome = recompute(six_rod, None, step_type=asked, base=base, edge=(0, 8), broken=[broken], budget=1e9,
                            max_evaluations=40)  # fmt: skip
        assert outcome.policy is not None and outcome.policy.step_type == labels[frozenset((0, 8))]


def _edited_cache(tmp_path, six_rod, edit) -> tuple:
    """A library file holding one recomputed policy (0-8 broken, base 0,4,8 over 0-4), `edit`ed
    as a text editor would; (its path, the base face, the policy found)."""
    library = PolicyLibrary(six_rod)
    face = stability.face_index(six_rod, [0, 4, 8])
    found = recompute(six_rod, library, base=face, edge=(0, 4), broken=[six_rod.cable_index(0, 8)], budget=BUDGET)
    assert found.status == FOUND
    path = tmp_path / "cache.yaml"
    library.save(path)
    data = yaml.safe_load(path.read_text())
    edit(data["policies"][0])
    path.write_text(yaml.safe_dump(data))
    return path, face, found.policy


def test_a_cached_policy_answers_with_the_h_measured_again_not_the_files(tmp_path, six_rod):
    path, face, policy = _edited_cache(tmp_path, six_rod, lambda entry: entry.update(heuristic=0.5))
    cached = recompute(six_rod, load_library(path, six_rod), base=face, edge=(0, 4), broken=[six_rod.cable_index(0, 8)])
    assert cached.status == CACHED and cached.policy.heuristic < 0
    assert abs(cached.policy.heuristic - policy.heuristic) < 1e-5


def test_an_actuated_length_outside_the_limits_never_loads(tmp_path, six_rod):
    path, _, policy = _edited_cache(tmp_path, six_rod, lambda entry: entry["actuated"].update({"3-9": 5.0}))
    with pytest.raises(PolicyError, match=r"policies\[0\]\.actuated\.3-9: 5\.0 m is outside \[0\.2, 0\.3\] m"):
        load_library(path, six_rod)
    name, metres = next(iter(policy.to_dict(six_rod)["actuated"].items()))
    other = 0.21 if metres > 0.25 else 0.29  # within the limits, not the length in `lengths`
    path, _, _ = _edited_cache(tmp_path, six_rod, lambda entry: entry["actuated"].update({name: other}))
    with pytest.raises(PolicyError, match=rf"actuated\.{name}: {other} m disagrees with lengths"):
        load_library(path, six_rod)
