"""The step guard: failed steps escalate (larger margin, then another edge), no policy runs three
times in a row on one base, ROTATE ↔ RECOVER cycles are cut."""

from __future__ import annotations

from tensegrity_roll.onboard.autonomy.step_guard import OTHER_EDGE, REPLAN, StepGuard


def test_a_failed_edge_is_replanned_with_a_larger_margin_then_given_up():
    guard = StepGuard(margin_step=0.003)
    edge = (3, frozenset((1, 7)), (frozenset({0}), frozenset()))
    assert guard.margin_for(edge) == 0.0
    assert guard.failed(edge, margin=0.0) == REPLAN
    assert guard.margin_for(edge) == 0.003 and edge not in guard.failed_edges
    assert guard.failed(edge, margin=0.003) == OTHER_EDGE
    assert edge in guard.failed_edges and guard.failed_steps == 2


def test_the_same_policy_is_never_commanded_three_times_running_on_one_base():
    guard = StepGuard()
    policy, other = (0.2, 0.3, 0.25), (0.2, 0.3, 0.26)
    for _ in range(2):
        assert guard.allowed(5, policy)
        guard.commanded(5, policy)
    assert not guard.allowed(5, policy)
    assert guard.allowed(5, other) and guard.allowed(6, policy)
    guard.commanded(5, other)
    assert guard.allowed(5, policy)


def test_tip_cycles_without_a_new_landing_are_cut_and_end_in_fault():
    guard = StepGuard(cycle_limit=2, cycle_faults=2)
    assert not guard.tipped_again()
    guard.landed_elsewhere()  # a chained step that reached a new face is not a cycle
    assert not guard.tipped_again()
    assert guard.tipped_again() and not guard.give_up
    assert not guard.tipped_again() and guard.tipped_again() and guard.give_up
