"""Decision points that small bugs slip through: guard order under simultaneous inputs, detector
thresholds, mass-weighted centre of mass, the greedy's refusal of a mechanism as its goal."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from tensegrity_roll.onboard.autonomy.break_detector import CableBreakDetector
from tensegrity_roll.onboard.autonomy.stepper import Inputs, State, StepMachine
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.search import greedy
from test_stability import prism

# every state's own transitions, highest priority first (the specification, written out by hand)
OWN = {
    State.REST: [("tipping", State.ROTATE), ("step_requested", State.DEFORM)],
    State.DEFORM: [("tipping", State.ROTATE), ("strike", State.STRIKE), ("settled", State.RECOVER)],
    State.ROTATE: [("strike", State.STRIKE), ("landed", State.RECOVER)],
    State.STRIKE: [("landed", State.RECOVER)],
    State.RECOVER: [("tipping", State.ROTATE), ("at_targets+at_rest", State.REST)],
}
GUARDS = ["estop", "fault", "cable_failure"]


def expected(state: State, on: set[str]) -> State:
    if "estop" in on:
        return State.ESTOP
    if "fault" in on:
        return State.FAULT
    if "cable_failure" in on and state in (State.REST, State.DEFORM):
        return State.RECOVER
    for name, target in OWN[state]:
        if name in on:
            return target
    return state


def inputs(on: set[str]) -> Inputs:
    flags = {}
    for name in on:
        for part in name.split("+"):
            flags[part] = "BUS_OFF" if part == "fault" else True
    return Inputs(**flags)


@pytest.mark.parametrize("state", list(OWN))
def test_simultaneous_inputs_follow_the_guard_order(state):
    names = GUARDS + [name for name, _ in OWN[state]]
    for size in range(len(names) + 1):
        for on in itertools.combinations(names, size):
            machine = StepMachine(state=state, entered=0.0)
            machine.tick(inputs(set(on)), 0.01)
            assert machine.state is expected(state, set(on)), f"{state.value} with {on}"


@pytest.mark.parametrize(("measured", "predicted", "flagged"), [
    (1.2, 4.0, False),  # above 0.25 × 4 N: a taut cable reading low, not a break
    (1.0, 4.0, False),  # exactly 0.25 × 4 N is not below it
    (0.9, 4.0, True),  # below 0.25 × 4 N and below the 1.5 N floor
    (1.6, 10.0, False),  # below 0.25 × 10 N but above the floor
    (1.4, 10.0, True),
    (0.0, 2.9, False),  # the model predicts under 3 N: never judged
    (0.0, 3.0, True),
])  # fmt: skip
def test_break_detector_near_its_thresholds(measured, predicted, flagged):
    detector = CableBreakDetector(2)
    for now in (0.0, 0.1, 0.25):
        detector.update(now, np.array([measured, 5.0]), np.array([predicted, 5.0]))
    assert detector.flagged == ([0] if flagged else [])


def test_centre_of_mass_is_weighted_by_the_node_masses():
    structure = prism(1.0)  # node 3 at (0, 0, 1) weighs 2 kg, the five others 1 kg
    com = stability.centre_of_mass(structure, structure.positions[None])[0]
    assert np.allclose(com, [2 / 7, 2 / 7, 4 / 7])
    row = stability.step_table(structure).find(0, 0, 1)
    assert np.isclose(stability.heuristic(structure, structure.positions[None], np.array([row]))[0, 0], 2 / 7)
    shape = relax(structure, structure.d_neutral)
    assert np.allclose(shape.centre_of_mass(structure.masses)[0], structure.masses @ shape.positions[0] / 7)


def test_greedy_never_returns_a_mechanism_as_its_goal(six_rod, monkeypatch):
    real = greedy._rigid_goal
    rejected = []

    def first_goal_is_a_mechanism(structure, lengths, positions, broken):
        if not rejected:
            rejected.append(lengths.copy())
            return False
        return real(structure, lengths, positions, broken)

    monkeypatch.setattr(greedy, "_rigid_goal", first_goal_is_a_mechanism)
    result = greedy.greedy_search(six_rod, stability.step_choice(six_rod, "CO"))
    assert len(rejected) == 1 and not np.array_equal(result.lengths, rejected[0])
    assert result.feasible and real(six_rod, result.lengths, result.equilibrium.positions[0], [])


def test_the_greedy_goal_test_refuses_a_real_mechanism(six_rod, six_neutral):
    """Not monkeypatched: cables 0 and 1 broken at one node leave a mechanism (relax says so)."""
    positions = six_neutral.positions[0]
    assert greedy._rigid_goal(six_rod, six_rod.d_neutral, positions, [])
    assert relax(six_rod, six_rod.d_neutral, start=positions, broken=[0, 1]).status == ["mechanism"]
    assert not greedy._rigid_goal(six_rod, six_rod.d_neutral, positions, [0, 1])


def test_greedy_reports_no_goal_when_every_candidate_is_a_mechanism(six_rod, monkeypatch):
    monkeypatch.setattr(greedy, "_rigid_goal", lambda *args: False)
    settings = greedy.GreedySettings(max_evaluations=60)
    result = greedy.greedy_search(six_rod, stability.step_choice(six_rod, "CO"), settings)
    assert not result.feasible and result.status != "found"


def test_break_detector_flags_after_exactly_the_debounce_and_clears():
    detector = CableBreakDetector(2, debounce=0.25)
    assert detector.update(0.0, np.zeros(2), np.array([5.0, 0.0])) == []
    assert detector.update(0.125, np.zeros(2), np.array([5.0, 0.0])) == []
    assert detector.update(0.25, np.zeros(2), np.array([5.0, 0.0])) == [0]  # held for exactly 0.25 s
    detector.clear(1)  # not flagged: nothing happens
    assert detector.flagged == [0]
    detector.clear(0)
    assert detector.flagged == []
    assert detector.update(0.375, np.zeros(2), np.array([5.0, 0.0])) == [0]  # still suspect: flagged again
