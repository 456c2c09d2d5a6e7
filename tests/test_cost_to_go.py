"""The planner's learned cost to go (issue 13: after the six-rod's 0-4 broke in the dynamic world,
the robot stepped back and forth over 1-10 for the rest of the run: the way on toward the goal had
no policy, and each of the two rests' best step led to the other)."""

from __future__ import annotations

import numpy as np
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
from tensegrity_roll.onboard.autonomy.cost_to_go import NO_EDGE, RADIUS, CostToGo, Rest
from tensegrity_roll.onboard.autonomy.odometry import Odometry
from tensegrity_roll.onboard.autonomy.planner import Planner, PlanRequest, edge_key
from tensegrity_roll.onboard.autonomy.stepper import State
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import failure_key, load_shipped_library

GOAL = (3.0, 0.0)


def _rest(faces, x, y=0.0):
    return Rest(frozenset(faces), np.array([x, y]))


def test_the_cost_to_go_is_the_straight_line_until_learned_and_never_falls():
    cost = CostToGo(GOAL, goal_radius=0.25)
    here = _rest({4}, 0.0)
    assert cost.estimate(here) == 2.75  # to the goal circle
    raised = cost.learn(here, 3.5)
    assert raised.estimate(here) == 3.5 and cost.estimate(here) == 2.75  # a new object; the old unchanged
    assert raised.estimate(_rest({4, 9}, 0.9 * RADIUS)) == 3.5  # the same rest: a shared face, near
    assert raised.estimate(_rest({4}, 2 * RADIUS)) == 2.75 - 2 * RADIUS  # another place
    assert raised.estimate(_rest({5}, 0.0)) == 2.75  # another face
    assert raised.learn(here, 3.2).estimate(here) == 3.5  # never lower
    nearby = raised.learn(_rest({4}, 0.8 * RADIUS), 3.8)  # raised in place: the first point keeps it
    assert len(nearby.learned) == 1 and nearby.estimate(here) == 3.8 and nearby.learned[0].x == 0.0
    step = nearby.learn(here, 0.7, frozenset({0, 8}))
    assert step.step_value(here, frozenset({0, 8})) == 0.7 and step.estimate(here) == 3.8
    assert step.step_value(here, frozenset({0, 4})) == 0.0 and step.step_value(here, NO_EDGE) == 3.8
    assert step.learn(here, float("nan")) is step  # nothing learned from a value that is not a number


def _walk(structure, steps: int, learn_plans: bool, learn_steps: bool = False, bounce: bool = False) -> list[int]:
    """The faces the planner rolls the six-rod onto from [0, 4, 8] toward GOAL (the odometry moves
    as planned) when the first face it reaches is a trap: there every step but the one back has no
    policy or, with `bounce`, every step lands back on the start (an over-roll). The learning is the
    controller's (`Controller._take_plan`, its REST entry; the controller's own test below):
    `learn_plans`, each rest left learns its planned step's value; `learn_steps`, each step learns
    its cost plus the cost to go from where it ended."""
    planner = Planner(structure, load_shipped_library(structure), GOAL, 2.0)
    start = next(f for f, face in enumerate(structure.faces) if set(face.nodes) == {0, 4, 8})
    odometry = Odometry(structure, relax(structure).positions[0], start, (0.0, 0.0))
    cost, trap, faces = CostToGo(GOAL), None, []
    for _ in range(steps):
        base, here = odometry.base, Rest(frozenset({odometry.base}), odometry.gcom())
        back = frozenset(set(structure.faces[base].nodes) & set(structure.faces[start].nodes))
        closed = [frozenset(e) for e in structure.faces[base].edges() if frozenset(e) != back]
        trapped = base == trap and not bounce
        skip = frozenset(edge_key(base, tuple(e), failure_key(set(), {})) for e in closed if trapped)
        result = planner.plan(PlanRequest(base, odometry.world(), here.position, odometry.shape, frozenset(), (),
                                          skip, cost_to_go=cost))  # fmt: skip
        if learn_plans:
            cost = cost.learn(here, result.value)
        odometry.land(start if bounce and base == trap else result.plan.policy.landing)
        if learn_steps:
            ended = Rest(frozenset({odometry.base}), odometry.gcom())
            cost = cost.learn(here, result.plan.cost + cost.estimate(ended), frozenset(result.plan.axis))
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


def test_the_controller_learns_at_each_plan_taken_and_each_step_landed(tmp_path, six_rod):
    """On the sim HAL: the start rest learns the first plan's value; once the first step has
    landed and the robot is back at rest, that step has learned its cost plus the cost to go from
    where it ended."""
    from tensegrity_roll.hal.rig import make_rig
    from tensegrity_roll.onboard.autonomy.controller import Controller
    from tensegrity_roll.onboard.autonomy.runlog import RunLog

    robot = SimulatedRobot(six_rod)
    rig = make_rig("sim", robot)
    controller = Controller(six_rod, load_shipped_library(six_rod), rig.actuators, rig.imu,
                            RunLog(tmp_path / "log.jsonl"), robot.base)  # fmt: skip
    start, plan, ended = controller._here(), None, None
    try:
        while ended is None and robot.time < 30.0:
            state = controller.machine.state
            rig.advance(0.02)
            controller.tick(robot.time)
            plan = plan or controller.plan
            if state is State.RECOVER and controller.machine.state is State.REST:
                ended = controller._here()
    finally:
        rig.close()
        controller.close()
        controller.log.close()
    assert plan is not None and ended is not None and controller.steps_completed == 1
    cost = controller.cost_to_go
    value = plan.cost + cost.estimate(ended)
    assert cost.step_value(start, frozenset(plan.axis)) == value > plan.cost
    straight = CostToGo(controller.config.goal, controller.config.goal_radius).estimate(start)
    assert cost.step_value(start, NO_EDGE) >= straight > 0.0  # a step's length plus what is left
