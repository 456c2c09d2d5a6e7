"""Symmetry groups, policy mapping, libraries (round trip, malformed files, lookup)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import PolicyLibrary, load_library, load_shipped_library
from tensegrity_roll.policies.policy import PolicyError
from tensegrity_roll.policies.symmetry import face_image, stabilising_mirror, symmetry_group
from tensegrity_roll.policies.verify import verify_policy


def test_symmetry_group_orders(six_rod, twelve_rod):
    assert len(symmetry_group(six_rod)) == 24
    assert len(symmetry_group(twelve_rod)) == 48


def test_symmetries_preserve_the_neutral_shape(twelve_rod, twelve_neutral):
    x = twelve_neutral.positions[0] - twelve_neutral.positions[0].mean(0)
    for element in symmetry_group(twelve_rod):
        assert np.allclose(x @ element.matrix.T, x[list(element.nodes)], atol=1e-6)


def test_the_sagittal_mirror_fixes_the_papers_pd_step(twelve_rod):
    face = stability.face_index(twelve_rod, [1, 3, 5, 7])  # paper (2,4,6,8)
    element = stabilising_mirror(twelve_rod, face, (1, 7))  # paper edge (2,8)
    assert element is not None and element.nodes == twelve_rod.mirror


@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_a_mapped_policy_gives_the_same_h_for_its_own_base_and_edge(robot, request):
    structure = request.getfixturevalue(robot)
    library = load_shipped_library(structure)
    policy = library.policies[0]
    group = symmetry_group(structure)
    rng = np.random.default_rng(0)
    for element in [group[k] for k in rng.choice(len(group), 4, replace=False)]:
        mapped = policy.mapped(structure, element)
        original, image = verify_policy(structure, policy), verify_policy(structure, mapped)
        assert image.ok and np.isclose(image.heuristic, original.heuristic, atol=1e-7)
        assert image.landing == face_image(structure, element, original.landing)


def test_library_answers_every_base_and_direction(six_rod):
    library = load_shipped_library(six_rod)
    table = stability.step_table(six_rod)
    for step in ("CO", "OC", "OO"):
        kind = six_rod.step_type(step)
        for row in table.select(kind.base, kind.landing):
            policy = library.find(step, int(table.base[row]), (int(table.a[row]), int(table.b[row])))
            assert policy is not None and policy.base == table.base[row]


def test_library_round_trip(tmp_path, six_rod):
    library = load_shipped_library(six_rod)
    path = tmp_path / "lib.yaml"
    library.save(path)
    again = load_library(path, six_rod)
    assert [p.lengths for p in again.policies] == [p.lengths for p in library.policies]
    assert [p.heuristic for p in again.policies] == [p.heuristic for p in library.policies]
    assert not list(tmp_path.glob(".*tmp"))  # the atomic write left no temporary file


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.update(schema_version=9), "schema_version must be 1"),
        (lambda d: d.update(robot_hash="0000"), "another definition"),
        (lambda d: d["policies"][0].update(lengths=[0.3] * 23), "expected 24 lengths"),
        (lambda d: d["policies"][0]["lengths"].__setitem__(3, 0.9), r"outside \[0.2, 0.3\]"),
        (lambda d: d["policies"][0].update(base=[0, 1, 2]), r"policies\[0\].base: nodes \[0, 1, 2\] are not a face"),
        (lambda d: d["policies"][0].update(step_type="XY"), "no step type 'XY'"),
        (lambda d: d["policies"][0].update(broken=["0-1"]), "no cable joins nodes 0 and 1"),
        (lambda d: d["policies"][0].pop("heuristic"), "missing field 'heuristic'"),
    ],
)
def test_malformed_libraries_are_rejected(tmp_path, six_rod, mutate, message):
    data = load_shipped_library(six_rod).to_dict()
    mutate(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(PolicyError, match=message):
        load_library(path, six_rod)


def test_not_yaml_is_rejected(tmp_path, six_rod):
    path = tmp_path / "bad.yaml"
    path.write_text("policies: [unclosed\n")
    with pytest.raises(PolicyError, match="not valid YAML"):
        load_library(path, six_rod)


def test_lookup_through_symmetry_of_a_failure_set(six_rod):
    library = PolicyLibrary(six_rod)
    policy = load_shipped_library(six_rod).policies[0]
    damaged = type(policy)(**{**vars(policy), "broken": frozenset({3})})
    library.add(damaged)
    element = symmetry_group(six_rod)[5]
    base, axis = face_image(six_rod, element, policy.base), element.map_nodes(policy.axis)
    found = library.find(policy.step_type, base, axis, (frozenset({element.cables[3]}), frozenset()))
    assert found is not None and found.broken == frozenset({element.cables[3]})
    assert library.find(policy.step_type, base, axis) is None


def test_shipped_policies_verify(six_rod, twelve_rod):
    for structure in (six_rod, twelve_rod):
        for policy in load_shipped_library(structure).policies:
            assert verify_policy(structure, policy).ok
            assert np.isclose(policy.energy, relax(structure, np.array(policy.lengths)).energy[0]
                              - relax(structure).energy[0], atol=1e-6)  # fmt: skip
