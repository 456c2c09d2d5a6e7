"""Greedy search and MGMC: feasibility, determinism, budgets, reproducibility."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.physics.robust import ModelError
from tensegrity_roll.onboard.search import greedy
from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
from tensegrity_roll.tools.mgmc import MgmcSettings, mgmc


@pytest.mark.parametrize("step", ["CO", "OC", "OO"])
def test_six_rod_greedy_finds_every_step(six_rod, step):
    result = greedy_search(six_rod, stability.step_choice(six_rod, step))
    assert result.status == "found" and result.heuristic <= 0
    assert six_rod.faces[result.landing].kind == six_rod.step_type(step).landing
    assert set(np.unique(result.lengths)) <= {0.2, 0.3}
    assert len(result.moved) == int(np.sum(result.lengths < 0.3))


@pytest.mark.parametrize("step", ["PD", "DP"])
def test_twelve_rod_symmetric_greedy_finds_every_step(twelve_rod, step):
    result = greedy_search(twelve_rod, stability.step_choice(twelve_rod, step), GreedySettings(symmetric=True),
                           mirror=twelve_rod.mirror)  # fmt: skip
    assert result.status == "found" and result.heuristic <= 0
    mirror = twelve_rod.mirror
    for c, (i, j) in enumerate(twelve_rod.cables):  # mirror pairs moved together
        assert result.lengths[c] == result.lengths[twelve_rod.cable_index(mirror[i], mirror[j])]


def test_greedy_is_deterministic_and_stops_at_the_first_leaf(six_rod):
    choice = stability.step_choice(six_rod, "CO")
    first, second = greedy_search(six_rod, choice), greedy_search(six_rod, choice)
    assert np.array_equal(first.lengths, second.lengths) and first.evaluations == second.evaluations
    # one cable fewer than the policy (every subset the search met before) does not tip
    for cable in first.moved:
        fewer = first.lengths.copy()
        fewer[cable] = six_rod.d_neutral[cable]
        shape = relax(six_rod, fewer)
        h, _ = stability.best_step(six_rod, shape.positions, choice)
        assert h[0] > 0 or not np.isfinite(h[0])


def test_greedy_respects_its_evaluation_budget(six_rod):
    result = greedy_search(six_rod, stability.step_choice(six_rod, "OO"), GreedySettings(max_evaluations=30))
    assert result.evaluations <= 30
    assert result.status == "evaluations" and result.heuristic > 0


def test_greedy_with_a_given_base_and_edge(six_rod):
    face = stability.face_index(six_rod, [0, 4, 8])
    choice = stability.step_choice(six_rod, "CO", face, (0, 4))
    result = greedy_search(six_rod, choice)
    assert result.base == face and set(result.edge) == {0, 4} and result.heuristic <= 0


def test_greedy_finer_levels_use_intermediate_lengths(six_rod):
    result = greedy_search(six_rod, stability.step_choice(six_rod, "OC"), GreedySettings(levels=3))
    assert result.heuristic <= 0
    assert set(np.round(np.unique(result.lengths), 9)) <= {0.2, 0.25, 0.3}


def test_mgmc_is_reproducible_and_never_worse_than_generation_one(six_rod):
    choice = stability.step_choice(six_rod, "OC")
    settings = MgmcSettings(generations=4, samples=40, delta=0.01, seed=7)
    first = mgmc(six_rod, choice, settings, progress=None)
    with ThreadPoolExecutor(2) as pool:
        second = mgmc(six_rod, choice, settings, executor=pool, workers=2, progress=None)
    assert np.allclose(first.lengths, second.lengths) and np.isclose(first.heuristic, second.heuristic)
    assert first.heuristic <= first.history[0]["min"]
    assert [h["generation"] for h in first.history] == [1, 2, 3, 4]
    assert np.all(first.lengths >= six_rod.d_min) and np.all(first.lengths <= six_rod.d_max)
    different = mgmc(six_rod, choice, MgmcSettings(generations=4, samples=40, seed=8), progress=None)
    assert not np.allclose(first.lengths, different.lengths)


# the greedy's bookkeeping (each test fails on a one-operator change of greedy_search) -----------
def counting_evaluations(monkeypatch) -> list[np.ndarray]:
    """Every batch of h the search computes, in order (the root's first)."""
    real, seen = greedy._scored, []

    def scored(*args):
        result, h, rows = real(*args)
        seen.append(h.copy())
        return result, h, rows

    monkeypatch.setattr(greedy, "_scored", scored)
    return seen


@pytest.mark.parametrize("step", ["CO", "OC", "OO"])
def test_rounding_level_noise_in_the_shapes_does_not_change_the_greedy_pick(six_rod, step, monkeypatch):
    """Symmetric moves tie up to rounding; another rounding of the solver (1e-12 m) must not change
    which equivalent step the search returns (docs/numerics.md, "Ties")."""
    choice = stability.step_choice(six_rod, step)
    plain = greedy_search(six_rod, choice)
    rng = np.random.default_rng(7)

    def noisy(*args, **kwargs):
        result = relax(*args, **kwargs)
        result.positions += rng.normal(scale=1e-12, size=result.positions.shape)
        return result

    monkeypatch.setattr(greedy, "relax", noisy)
    again = greedy_search(six_rod, choice)
    assert np.array_equal(again.lengths, plain.lengths)
    assert (again.edge, again.landing, again.evaluations) == (plain.edge, plain.landing, plain.evaluations)


def test_greedy_counts_every_relaxation_and_keeps_the_best_h_it_met(six_rod, monkeypatch):
    seen = counting_evaluations(monkeypatch)
    result = greedy_search(six_rod, stability.step_choice(six_rod, "OO"), GreedySettings(max_evaluations=30))
    assert result.evaluations == sum(h.size for h in seen) and result.expansions == len(seen) - 1
    assert result.status == "evaluations" and result.heuristic == min(float(h.min()) for h in seen)
    assert result.heuristic < float(seen[0][0])  # better than the neutral it started from


@pytest.mark.parametrize("robust", [None, ModelError()], ids=["nominal", "robust"])
def test_greedy_that_starts_on_a_goal_returns_it_without_searching(six_rod, robust):
    choice = stability.step_choice(six_rod, "CO")
    settings = GreedySettings(robust=robust)
    found = greedy_search(six_rod, choice, settings)
    again = greedy_search(six_rod, choice, settings, start_lengths=found.lengths)
    assert found.status == again.status == "found" and again.evaluations == 1 and again.expansions == 0
    assert np.array_equal(again.lengths, found.lengths) and again.moved == []
    if robust is None:
        assert again.robust_heuristic is found.robust_heuristic is None
    else:  # the root's own robust h (relaxed from another start: the same shape to within 0.1 mm of h)
        assert again.robust_heuristic == pytest.approx(found.robust_heuristic, abs=1e-4)


def test_greedy_with_one_free_actuator_is_exhausted_after_its_one_move(six_rod, monkeypatch):
    seen = counting_evaluations(monkeypatch)
    jammed = {c: float(six_rod.d_neutral[c]) for c in range(1, six_rod.n_cables)}
    result = greedy_search(six_rod, stability.step_choice(six_rod, "CO"), jammed=jammed)
    assert result.status == "exhausted" and result.evaluations == 2 and [h.size for h in seen] == [1, 1]


def test_greedy_stops_at_its_time_budget(six_rod):
    result = greedy_search(six_rod, stability.step_choice(six_rod, "OO"), GreedySettings(time_budget=1e-9))
    assert result.status == "time" and result.expansions == 0 and result.evaluations == 1


MECHANISM = ("0-4", "0-8", "4-8", "0-10", "0-5")  # five cables broken: the six-rod's shape is not determined


@pytest.mark.parametrize("gravity", [False, True])
def test_greedy_on_a_mechanism_answers_at_once_with_the_reason(six_rod, monkeypatch, gravity):
    from tensegrity_roll.onboard.physics.ground import Gravity

    seen = counting_evaluations(monkeypatch)
    broken = [six_rod.cable_index(*map(int, name.split("-"))) for name in MECHANISM]
    settings = GreedySettings(max_evaluations=2_000, gravity=Gravity() if gravity else None)
    result = greedy_search(six_rod, stability.step_choice(six_rod, "CO"), settings, broken=broken)
    neighbours = 2 * (six_rod.n_cables - len(broken))  # each free cable moved alone to either limit: none rigid
    assert result.status == "no_prestress" and not result.ok and result.expansions == 0
    assert result.evaluations == 1 + neighbours
    assert len(seen) == 1 and result.moved == []  # the root only: nothing searched
    assert result.reason.startswith("the damaged structure is a mechanism (smallest stiffness ")
    assert result.reason.endswith("no actuator moved alone to either of its limits makes it rigid")
    assert result.message.startswith("no prestress: ") and result.message.endswith(result.reason)


def test_greedy_on_a_damaged_but_rigid_structure_still_searches(six_rod):
    result = greedy_search(six_rod, stability.step_choice(six_rod, "OO"), broken=[six_rod.cable_index(0, 4)])
    assert result.status == "found" and result.ok and result.reason == ""  # not refused: it tips


def test_greedy_searches_on_from_a_mechanism_an_actuator_makes_rigid(six_rod):
    """0-4 and 0-5 broken: a mechanism at the neutral; a shortened cable makes it rigid again, and the
    search finds a rigid, tipping shape (refusing at the root would have lost it; the recompute test
    verifies the policy)."""
    broken = [six_rod.cable_index(0, 4), six_rod.cable_index(0, 5)]
    assert relax(six_rod, six_rod.d_neutral, broken=broken).status[0] == "mechanism"
    result = greedy_search(six_rod, stability.step_choice(six_rod, "CO"), broken=broken)
    assert result.status == "found" and result.ok and result.expansions > 0 and result.moved
    assert relax(six_rod, result.lengths, broken=broken).status[0] == "converged" and result.heuristic < 0


class TickingClock:
    """A clock (s) that advances one second each time it is read: the budget test without wall time."""

    def __init__(self, start: float = 1000.0) -> None:
        self.now = start - 1.0

    def __call__(self) -> float:
        self.now += 1.0
        return self.now


def test_greedy_measures_its_budget_and_seconds_as_time_spent_since_it_began(six_rod):
    clock = TickingClock()
    result = greedy_search(six_rod, stability.step_choice(six_rod, "OO"), GreedySettings(time_budget=2.5),
                           clock=clock)  # fmt: skip
    # read at 1000 (began), 1001 and 1002 (within budget: expand), 1003 (spent 3 s: stop), 1004 (seconds)
    assert result.status == "time" and result.expansions == 2 and result.seconds == 4.0


def test_greedy_checks_its_time_budget_inside_a_large_expansion(six_rod):
    settings = GreedySettings(levels=greedy.MAX_LEVELS, time_budget=1.5)
    result = greedy_search(six_rod, stability.step_choice(six_rod, "OO"), settings, clock=TickingClock())
    assert result.status == "time" and result.expansions == 1
    assert result.evaluations == 1 + greedy.EXPANSION_CHUNK  # the root, then the first batch of children only


def test_greedy_refuses_more_levels_than_make_sense(six_rod):
    with pytest.raises(TensegrityError, match="at most 101"):
        greedy.length_levels(six_rod, greedy.MAX_LEVELS + 1)
