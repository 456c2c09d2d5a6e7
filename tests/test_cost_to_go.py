"""The planner's learned cost to go (issue 13: after the six-rod's 0-4 broke in the dynamic world,
the robot stepped back and forth over 1-10 for the rest of the run: the way on toward the goal had
no policy, and each of the two rests' best step led to the other)."""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.autonomy.cost_to_go import RADIUS, REST, CostToGo
from tensegrity_roll.onboard.autonomy.odometry import Odometry
from tensegrity_roll.onboard.autonomy.planner import Planner, PlanRequest, edge_key
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import failure_key, load_shipped_library

GOAL = (3.0, 0.0)


def test_the_cost_to_go_is_the_straight_line_until_learned_and_never_falls():
    cost = CostToGo(GOAL)
    here = np.array([0.0, 0.0])
    assert cost.estimate(4, here) == 3.0
    raised = cost.learn(4, here, 3.5)
    assert raised.estimate(4, here) == 3.5 and cost.estimate(4, here) == 3.0  # a new object; the old unchanged
    assert raised.estimate(4, np.array([0.9 * RADIUS, 0.0])) == 3.5  # the same rest
    assert raised.estimate(4, np.array([2 * RADIUS, 0.0])) == 3.0 - 2 * RADIUS  # another place
    assert raised.estimate(5, here) == 3.0  # another face
    assert raised.learn(4, here, 3.2) is raised  # never lower
    assert raised.learn(4, here, 3.8).learned == ((4, REST, 0.0, 0.0, 3.8),)  # replaced, not added
    step = raised.learn(4, here, 0.7, frozenset({0, 8}))
    assert step.step_value(4, here, frozenset({0, 8})) == 0.7 and step.estimate(4, here) == 3.5
    assert step.step_value(4, here, frozenset({0, 4})) == 0.0  # not learned


def _walk(structure, steps: int, learn_plans: bool, learn_steps: bool = False, bounce: bool = False) -> list[int]:
    """The faces the planner rolls the six-rod onto from [0, 4, 8] toward GOAL (the odometry moves
    as planned) when the first face it reaches is a trap: there every step but the one back has no
    policy or, with `bounce`, every step lands back on the start (an over-roll). The controller's
    learning, as `Controller._take_plan` and its REST entry do it: `learn_plans`, each rest left
    learns its planned step's value; `learn_steps`, each step learns its length plus the cost to
    go from where it ended."""
    planner = Planner(structure, load_shipped_library(structure), GOAL, 2.0)
    start = next(f for f, face in enumerate(structure.faces) if set(face.nodes) == {0, 4, 8})
    odometry = Odometry(structure, relax(structure).positions[0], start, (0.0, 0.0))
    cost, trap, faces = CostToGo(GOAL), None, []
    for _ in range(steps):
        base, here = odometry.base, odometry.gcom()
        back = frozenset(set(structure.faces[base].nodes) & set(structure.faces[start].nodes))
        closed = [frozenset(e) for e in structure.faces[base].edges() if frozenset(e) != back]
        trapped = base == trap and not bounce
        skip = frozenset(edge_key(base, tuple(e), failure_key(set(), {})) for e in closed if trapped)
        result = planner.plan(PlanRequest(base, odometry.world(), here, odometry.shape, frozenset(), (), skip,
                                          cost_to_go=cost))  # fmt: skip
        if learn_plans:
            cost = cost.learn(base, here, result.value)
        odometry.land(start if bounce and base == trap else result.plan.policy.landing)
        if learn_steps:
            cost = cost.learn(base, here, result.plan.length + cost.estimate(odometry.base, odometry.gcom()),
                              frozenset(result.plan.axis))  # fmt: skip
        trap = trap if trap is not None else odometry.base
        faces.append(odometry.base)
    return faces


def test_a_rest_whose_only_way_out_leads_back_is_left_another_way(six_rod):
    """Without learning the planner alternates between the start and the trap for ever; with it the
    start learns after one back-and-forth that the trap costs more, and the robot goes round."""
    blind = _walk(six_rod, 6, learn_plans=False)
    assert len(set(blind)) == 2 and blind[0::2] == [blind[0]] * 3  # back and forth, no progress
    learned = _walk(six_rod, 6, learn_plans=True)
    assert len(set(learned)) > 2 and learned[:2] == blind[:2]


def test_a_step_that_keeps_landing_elsewhere_gets_dearer_until_another_is_taken(six_rod):
    """Every step from the trap rolls back onto the start (the broken six-rod's over-rolls in the
    dynamic world): the planned values never change, so learning them alone still loops; learning
    what each step cost breaks the loop."""
    planned_only = _walk(six_rod, 12, learn_plans=True, bounce=True)
    assert len(set(planned_only)) == 2
    learned = _walk(six_rod, 12, learn_plans=True, learn_steps=True, bounce=True)
    assert len(set(learned)) > 2 and learned[:2] == planned_only[:2]
