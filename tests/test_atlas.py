"""Failure atlas: symmetry reduction, resume after a kill, local vs Dask, round trip, onboard lookup."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.policies.library import failure_key, load_libraries, load_library
from tensegrity_roll.policies.symmetry import face_image, symmetry_group
from tensegrity_roll.tools.atlas import AtlasSettings, build_atlas, enumerate_cases, failure_sets

SMALL = AtlasSettings(generations=2, samples=20, pairs="none", steps=("OC",))


def content(path, structure):
    """What an atlas decides (wall-clock seconds left out)."""
    return [(p.step_type, p.base, p.axis, p.broken, p.lengths, p.heuristic, p.energy, p.evaluations)
            for p in load_library(path, structure).policies]  # fmt: skip


def orbit_count_by_burnside(structure, pairs, steps=()):
    """Number of orbits = (1/|G|) Σ_g |cases fixed by g|, counted independently of the atlas code."""
    table = stability.step_table(structure)
    cases = set()
    for broken in failure_sets(structure, pairs):
        for step in structure.step_types:
            if steps and step.name not in steps:
                continue
            for row in table.select(step.base, step.landing):
                cases.add((frozenset(broken), step.name, int(table.base[row]),
                           frozenset((int(table.a[row]), int(table.b[row])))))  # fmt: skip
    group = symmetry_group(structure)
    fixed = 0
    for g in group:
        for broken, step, base, edge in cases:
            image = (g.map_cable_set(broken), step, face_image(structure, g, base), frozenset(g.map_nodes(edge)))
            fixed += image == (broken, step, base, edge)
    return len(cases), fixed / len(group)


@pytest.mark.parametrize("robot, pairs", [("six_rod", "none"), ("twelve_rod", "none"), ("six_rod", "adjacent")])
def test_symmetry_reduction_counts(request, robot, pairs):
    structure = request.getfixturevalue(robot)
    distinct, mapping = enumerate_cases(structure, pairs)
    total, orbits = orbit_count_by_burnside(structure, pairs)
    assert len(mapping) == total and len(distinct) == orbits
    if (robot, pairs) == ("six_rod", "none"):
        assert (total, len(distinct)) == (1440, 60)  # 24 cables × 60 steps, every single failure alike


def test_resume_after_an_interruption(tmp_path, six_rod):
    fresh = build_atlas("six-rod", tmp_path / "fresh", SMALL, workers=2, progress=False)
    first = build_atlas("six-rod", tmp_path / "resumed", SMALL, workers=2, limit=3, progress=False)
    assert first.computed == 3
    journal = tmp_path / "resumed" / "journal.jsonl"
    with open(journal, "a") as stream:
        stream.write('{"case": [[0], "OC"')  # a torn line, as a kill mid-write leaves it
    second = build_atlas("six-rod", tmp_path / "resumed", SMALL, workers=2, progress=False)
    assert second.reused == 3 and second.computed == fresh.distinct - 3
    resumed, fresh_atlas = tmp_path / "resumed" / "six-rod.yaml", tmp_path / "fresh" / "six-rod.yaml"
    assert content(resumed, six_rod) == content(fresh_atlas, six_rod)


def test_dask_local_cluster_gives_the_same_atlas(tmp_path, six_rod):
    from distributed import LocalCluster

    local = build_atlas("six-rod", tmp_path / "local", SMALL, workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = build_atlas("six-rod", tmp_path / "dask", SMALL, scheduler=cluster.scheduler_address, progress=False)
    assert remote.computed == local.computed
    assert content(tmp_path / "dask" / "six-rod.yaml", six_rod) == content(tmp_path / "local" / "six-rod.yaml", six_rod)


def test_atlas_round_trip_and_onboard_lookup(tmp_path, six_rod):
    summary = build_atlas("six-rod", tmp_path, SMALL, workers=2, progress=False)
    atlas = load_library(summary.library, six_rod)
    assert atlas.policies and all(p.broken for p in atlas.policies)
    library = load_libraries(six_rod, [summary.library])
    policy = atlas.policies[0]
    for g in symmetry_group(six_rod)[:6]:  # every symmetric failure and step answers by lookup
        found = library.find(policy.step_type, face_image(six_rod, g, policy.base), g.map_nodes(policy.axis),
                             failure_key(g.map_cable_set(policy.broken)))  # fmt: skip
        assert found is not None and np.isclose(found.heuristic, policy.heuristic)
