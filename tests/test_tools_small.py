"""The workstation tools that had no test: the reference relaxations, the library builder, the
failure survey — small, fast cases that check what each produces, not only that it runs."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import load_library
from tensegrity_roll.policies.verify import verify_policy
from tensegrity_roll.tools import build_libraries, failure_survey
from tensegrity_roll.tools.mgmc import MgmcSettings
from tensegrity_roll.tools.reference_relax import numpy_reference_relax, reference_relax


def cable_lengths(structure, positions):
    x = np.asarray(positions)
    return np.linalg.norm(x[structure.cables[:, 1]] - x[structure.cables[:, 0]], axis=1)


@pytest.mark.parametrize("solver", [reference_relax, numpy_reference_relax])
def test_reference_relaxations_reach_the_packages_equilibrium(six_rod, six_neutral, solver):
    lengths = six_rod.d_neutral.copy()
    lengths[[0, 5]] = 0.26  # a deformed actuation, started from the neutral shape
    ours = relax(six_rod, lengths, start=six_neutral.positions[0], settings=None)
    start = six_neutral.positions[0]
    positions, iterations = solver(six_rod, lengths.tolist() if solver is reference_relax else lengths,
                                   start.tolist() if solver is reference_relax else start, tol=1e-6)  # fmt: skip
    assert 0 < iterations < 100_000
    assert np.allclose(cable_lengths(six_rod, positions), cable_lengths(six_rod, ours.positions[0]), atol=2e-4)
    rods = np.linalg.norm(np.asarray(positions)[six_rod.rods[:, 1]] - np.asarray(positions)[six_rod.rods[:, 0]],
                          axis=1)  # fmt: skip
    assert np.allclose(rods, six_rod.rod_lengths, atol=1e-6)


def test_build_libraries_writes_a_verified_loadable_library(six_rod, tmp_path, monkeypatch, capsys):
    def quick_mgmc(structure, step, settings, executor, workers, initial=None):  # MGMC itself is tested elsewhere
        policy = initial or build_libraries.greedy_policy(structure, step, False)
        return replace(policy, method="mgmc", settings={"init": "greedy" if initial else "uniform"})

    monkeypatch.setattr(build_libraries, "mgmc_policy", quick_mgmc)
    assert build_libraries.main(["six-rod", "--workers", "1", "--out", str(tmp_path)]) == 0
    library = load_library(tmp_path / "six-rod.yaml", six_rod)
    per_step = 5  # greedy, MGMC uniform, MGMC from the greedy, robust greedy, robust MGMC
    assert len(library.policies) == per_step * len(six_rod.step_types)
    assert all(verify_policy(six_rod, p).ok and p.robust_heuristic is not None for p in library.policies)
    table = capsys.readouterr().out
    assert table.count("| six-rod |") == len(library.policies) and "| CO | greedy |" in table
    assert table.count(" J over the neutral  ") == len(library.policies)  # each policy's line names its energy
    assert "| elastic energy over the neutral (J) |" in table


def test_mgmc_policy_from_the_greedy_keeps_at_least_the_greedys_h(six_rod):
    greedy = build_libraries.greedy_policy(six_rod, "CO", False)
    with ThreadPoolExecutor(1) as executor:
        policy = build_libraries.mgmc_policy(six_rod, "CO", MgmcSettings(generations=2, samples=8, delta=0.01),
                                             executor, 1, initial=greedy)  # fmt: skip
    assert policy.method == "mgmc" and policy.settings["init"] == "greedy"
    assert policy.heuristic <= greedy.heuristic + 1e-7 and policy.status == "feasible"  # 1e-7 m: re-relaxation


def test_survey_computes_each_orbit_under_the_failure_sets_stabiliser_once(six_rod):
    # no cable broken: the whole symmetry group fixes the (empty) failure set; a single cable of the
    # six-rod has a trivial stabiliser (24 cables, one orbit of the 24-element group)
    # a budget no loaded machine exhausts: every one of these steps is found (in ~0.1 s unloaded)
    # and a search ends when it finds, so the outcome does not depend on the machine's speed
    rows = failure_survey.survey_failure(six_rod, [], budget=60.0)
    steps = sum(len(failure_survey.stability.step_table(six_rod).select(s.base, s.landing)) for s in six_rod.step_types)
    assert len(rows) == steps
    computed = [r for r in rows if r["computed"]]
    assert len(computed) == len(six_rod.step_types)  # one step per type: symmetry maps it onto all others
    assert all(r["heuristic"] <= 0 for r in rows if r["found"])
    assert any(r["found"] for r in rows)


def test_failure_survey_maps_symmetric_failure_sets_and_writes_its_report(tmp_path, monkeypatch, capsys):
    calls = []

    def fake_recompute(structure, library, *, step_type, base, edge, broken, budget, alternatives):
        calls.append(tuple(broken))
        policy = type("P", (), {"heuristic": -0.01 if step_type == "CO" else 0.02, "energy": 1.0})()
        return type("R", (), {"status": "found" if step_type == "CO" else "not feasible within budget",
                              "policy": policy, "evaluations": 3})()  # fmt: skip

    monkeypatch.setattr(failure_survey, "recompute", fake_recompute)
    assert failure_survey.main(["--six-pairs", "0", "--twelve-cables", "0", "--twelve-pairs", "0",
                                "--out", str(tmp_path)]) == 0  # fmt: skip
    report = json.loads((tmp_path / "failure-survey.json").read_text())
    six = report["robots"][0]
    assert six["robot"] == "six-rod" and len(six["failures"]) == 24  # every single cable
    assert six["computed_failure_sets"] == len({c for c in calls})  # the others mapped by symmetry
    assert six["computed_failure_sets"] < 24
    assert six["summary"]["per_step"]["CO"]["every"] == 24 and six["summary"]["some"] == 24
    assert "(by symmetry)" in (tmp_path / "failure-survey.md").read_text()
    assert "wrote" in capsys.readouterr().out


def test_benchmark_figures_beside_the_numpy_reference_name_each_work_and_its_ratio():
    from tensegrity_roll.tools.benchmark import against_numpy_reference

    calls = []
    figures = against_numpy_reference({"twice": lambda: calls.append(1)}, 1, "demo")
    assert len(calls) == 2  # a warm-up round, then the measured one
    assert set(figures) == {"demo_numpy_reference_cpu_ms", "twice_ms", "twice_cpu_ms", "twice_over_numpy"}
    reference = figures["demo_numpy_reference_cpu_ms"]
    assert reference > 0 and figures["twice_over_numpy"] == pytest.approx(figures["twice_cpu_ms"] / reference)


def test_benchmark_subprocesses_read_bytecode_even_where_the_environment_forbids_writing_it(monkeypatch, tmp_path):
    from tensegrity_roll.tools.benchmark import _bytecode_environment

    monkeypatch.delenv("PYTHONPYCACHEPREFIX", raising=False)
    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    env = _bytecode_environment(str(tmp_path))
    assert "PYTHONDONTWRITEBYTECODE" not in env and env["PYTHONPYCACHEPREFIX"] == str(tmp_path)
    monkeypatch.delenv("PYTHONDONTWRITEBYTECODE")
    assert "PYTHONPYCACHEPREFIX" not in _bytecode_environment(str(tmp_path))  # bytecode beside the sources
