"""Planner: which step to take next from the current base, and the policy for it.

The controller asks at rest: `planner.request(PlanRequest(...))`, then `planner.poll()` each tick
until it returns a `PlanResult`. With `background=True` (the robot, in real time) the search runs
on a worker thread (`worker.Worker`), so a recompute's seconds never stop the fixed-rate loop:
`request` hands the snapshot over (and is ignored while a search is pending), `poll` returns None
until it is done. Inline otherwise (the bench on a simulated clock: the first poll has it).
`cancel()` drops a request whose premise changed (a new failure).

A request is a snapshot (arrays copied, sets frozen), so the search never reads the controller's
live state. Candidates are the rotation edges out of the support polygon the robot rests on
(`PlanRequest.steps`, from the controller's rest model: a sagging robot may rest on two faces at
once, whose shared edge is no step; each edge is tried from the face that holds it), or of the
base polygon without one, cheapest first: a step's value is the ground distance its tip moves
the centre of mass (the model's tip, `odometry.tip`), a tenth of it more per later step type of
the robot (OO costs more than CO), plus the cost to go from where it lands (`cost_to_go`: the
straight line to the goal until the controller has learned more; a real-time search that does not
rock back and forth between two rests). For each, the library answers
through symmetry; when it has no policy for the failure set, the onboard recompute searches one
within `recompute_budget` s (with the robust objective and `margin` when the planner has them).
An edge without a policy is reported back in `infeasible` so that it is not tried again for this
failure set. An edge whose step failed before (`PlanRequest.margins`) is replanned by the
recompute with the larger margin it asks for, bypassing the library and its cache; a policy the
step guard blocks (`PlanRequest.blocked`: already commanded twice in a row on this base) is not
returned again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from tensegrity_roll.onboard.autonomy.command import with_jams
from tensegrity_roll.onboard.autonomy.cost_to_go import CostToGo, Rest
from tensegrity_roll.onboard.autonomy.odometry import seated, tip
from tensegrity_roll.onboard.autonomy.step_guard import StepGuard
from tensegrity_roll.onboard.autonomy.worker import Worker
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose, stability
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax
from tensegrity_roll.onboard.physics.robust import ModelError
from tensegrity_roll.onboard.search.recompute import Recomputed, recompute, step_type_of
from tensegrity_roll.policies.library import FailureKey, PolicyLibrary, failure_key
from tensegrity_roll.policies.policy import Policy

# a later step type of the robot costs this fraction of the step's length more (0.5, the weight the
# old ranking by direction gave it, made the six-rod zigzag: default bench 1.291 → 1.630 m from the goal)
STEP_TYPE_COST = 0.1
HELD_SHAPE = RelaxSettings(tol=1e-4, check_rigidity=False)  # the policy's shape, for the landing normals
EdgeKey = tuple[int, frozenset[int], FailureKey]  # (base face, rotation edge's two nodes, failure set)


def edge_key(base: int, axis: tuple[int, int], failure: FailureKey) -> EdgeKey:
    return base, frozenset(axis), failure


@dataclass
class StepPlan:
    step_type: str
    base: int
    axis: tuple[int, int]
    policy: Policy
    shape: np.ndarray | None = None  # (N, 3) m body frame: the policy's shape (the landing normals)
    cost: float = 0.0  # m: the step's own cost (`Candidate.cost`)


class Candidate(NamedTuple):
    """A step the planner may take; candidates sort by value (then step type, row)."""

    value: float  # m: its cost plus the cost to go from where it lands (or what it cost before)
    step_type: str
    row: int  # step-table row
    cost: float  # m: how far the tip moves the centre of mass on the ground, more for a later step type


@dataclass(frozen=True)
class PlanRequest:
    """What the planner needs, copied at the moment of asking."""

    base: int  # face the robot rests on
    world: np.ndarray  # (N, 3) m: node positions in the world (odometry)
    gcom: np.ndarray  # (3,) m: ground projection of the centre of mass
    shape: np.ndarray  # (N, 3) m: the model shape (body frame), the recompute's start
    broken: frozenset[int]
    jammed: tuple[tuple[int, float], ...]  # (cable, held length m), sorted
    skip: frozenset[EdgeKey]  # edges known to fail for this failure set
    margins: tuple[tuple[EdgeKey, float], ...] = ()  # failed edges: the margin (m) a replan must keep
    blocked: frozenset[tuple[int, tuple[int, ...]]] = frozenset()  # (base, policy identity) not to repeat
    steps: tuple[tuple[int, int, int], ...] | None = None  # (face, a, b) out of the rest; None: the base's edges
    cost_to_go: CostToGo | None = None  # learned costs to go (None: the straight line to the planner's goal)
    rests: tuple[frozenset[int], ...] | None = None  # per face, the faces of its rest (None: each alone)

    @property
    def failure(self) -> FailureKey:
        return failure_key(self.broken, dict(self.jammed))


@dataclass(frozen=True)
class RecomputeRecord:
    """One onboard recompute the planner ran, for the run log."""

    step_type: str
    base: int
    axis: tuple[int, int]
    outcome: Recomputed


@dataclass
class PlanResult:
    """`plan` None: no candidate edge has a policy (no step possible from this base). `value` (m):
    the planned step's (its length plus the cost to go from where it lands; module docstring)."""

    plan: StepPlan | None
    value: float | None = None
    infeasible: list[EdgeKey] = field(default_factory=list)
    recomputes: list[RecomputeRecord] = field(default_factory=list)

    @property
    def proven(self) -> bool:
        """Every recompute that found nothing searched its whole space (greedy status
        "exhausted"): no step exists, rather than none found within the budget."""
        return all(r.outcome.policy is None or r.outcome.policy.settings.get("search_status") == "exhausted"
                   for r in self.recomputes if not r.outcome.ok)  # fmt: skip


class Planner:
    """See the module docstring."""

    def __init__(self, structure: Structure, library: PolicyLibrary, goal: tuple[float, float],
                 recompute_budget: float, background: bool = False, margin: float = 0.0,
                 robust: ModelError | None = None) -> None:  # fmt: skip
        self.structure, self.library = structure, library
        self.goal = np.array([*goal, 0.0])
        self.recompute_budget = recompute_budget
        self.margin, self.robust = margin, robust
        self._worker = Worker(background, "planner")

    def request(self, request: PlanRequest) -> None:
        """Start planning for `request`, unless a search is already pending."""
        self._worker.start(self.plan, request)

    @property
    def pending(self) -> bool:
        """A request is being planned, or its result waits to be polled."""
        return self._worker.pending

    def poll(self) -> PlanResult | None:
        """The result of the pending request, once it is there (None until then)."""
        done, result = self._worker.take()
        return result if done else None

    def cancel(self) -> None:
        """Forget the pending request: its result will not be returned."""
        self._worker.drop()

    def close(self) -> None:
        self._worker.close()

    def plan(self, request: PlanRequest) -> PlanResult:
        """The best candidate edge with a policy; see the module docstring."""
        table = stability.step_table(self.structure)
        result = PlanResult(None)
        for candidate in self.ranked(request):
            row = candidate.row
            face, axis = int(table.base[row]), (int(table.a[row]), int(table.b[row]))
            key = edge_key(face, axis, request.failure)
            if key in request.skip:
                continue
            policy = self._policy_for(request, face, candidate.step_type, axis, result)
            if policy is not None:
                result.plan = StepPlan(candidate.step_type, face, policy.axis, policy,
                                       self._held_shape(request, policy), candidate.cost)  # fmt: skip
                result.value = candidate.value
                return result
            result.infeasible.append(key)
        return result

    def candidates(self, request: PlanRequest) -> list[tuple[str, int]]:
        """(step type, step-table row) out of the request's rest, cheapest first (`ranked`)."""
        return [(candidate.step_type, candidate.row) for candidate in self.ranked(request)]

    def ranked(self, request: PlanRequest) -> list[Candidate]:
        """The steps out of the request's rest (`PlanRequest.steps`, else the base's rows), cheapest
        first (module docstring)."""
        table = stability.step_table(self.structure)
        cost_to_go = request.cost_to_go or CostToGo((float(self.goal[0]), float(self.goal[1])))
        rows = np.flatnonzero(table.base == request.base) if request.steps is None else \
            np.array([table.find(face, a, b) for face, a, b in request.steps], dtype=np.intp)
        rest_of = (lambda face: request.rests[face]) if request.rests is not None else (lambda face: frozenset({face}))
        here = Rest(rest_of(request.base), request.gcom)
        ranked = []
        for row in rows:
            kinds = [(s.base, s.landing) for s in self.structure.step_types if s.base == table.base_kind[row]]
            if (table.base_kind[row], table.neighbour_kind[row]) not in kinds:
                continue
            order = kinds.index((table.base_kind[row], table.neighbour_kind[row]))  # later step types (OO) cost more
            landed = self._landing_position(request, int(row))
            cost = float(np.linalg.norm(landed - request.gcom[:2])) * (1.0 + STEP_TYPE_COST * order)
            planned = cost + cost_to_go.estimate(Rest(rest_of(int(table.neighbour[row])), landed))
            taken = cost_to_go.step_value(here, frozenset((int(table.a[row]), int(table.b[row]))))
            value = max(planned, taken)  # a step taken before from here costs at least what it cost then
            label = step_type_of(self.structure, int(row), sorted(request.broken))  # a broken base edge: open
            ranked.append(Candidate(round(value, stability.H_DECIMALS), label, int(row), cost))  # ties exact
        return sorted(ranked)

    def _landing_position(self, request: PlanRequest, row: int) -> np.ndarray:
        """(2,) m: the ground projection of the centre of mass once the model has tipped over `row`
        (from the face of the rest that holds its edge, as the odometry tips it)."""
        face = int(stability.step_table(self.structure).base[row])
        world = request.world if face == request.base else seated(self.structure, request.world, face)
        turn, pivot = tip(self.structure, request.shape, world, row)
        landed = (world - pivot) @ turn.T + pivot
        return stability.centre_of_mass(self.structure, landed[None])[0, :2]

    def _policy_for(self, request: PlanRequest, face: int, step_type: str, axis: tuple[int, int],
                    result: PlanResult) -> Policy | None:  # fmt: skip
        """A policy for the step from `face` (the base or a face of its rest) over `axis`."""
        replan = dict(request.margins).get(edge_key(face, axis, request.failure))
        policy = None if replan is not None else self.library.find(step_type, face, axis, request.failure)
        if policy is not None and self._allowed(face, request, policy):
            return policy
        outcome = recompute(self.structure, None if replan is not None else self.library, step_type=None,
                            base=face, edge=axis, broken=sorted(request.broken), jammed=dict(request.jammed),
                            budget=self.recompute_budget, alternatives=False, start_shape=request.shape,
                            margin=max(self.margin, replan or 0.0), robust=self.robust)  # fmt: skip
        result.recomputes.append(RecomputeRecord(step_type, face, axis, outcome))
        policy = outcome.policy if outcome.ok else None
        return policy if policy is not None and self._allowed(face, request, policy) else None

    def _held_shape(self, request: PlanRequest, policy: Policy) -> np.ndarray:
        """The shape the policy holds (body frame of `request.shape`), computed here, off the tick."""
        held = relax(self.structure, with_jams(np.array(policy.lengths), dict(request.jammed)), start=request.shape,
                     broken=sorted(request.broken), settings=HELD_SHAPE)  # fmt: skip
        return pose.align_shape(held.positions[0], request.shape)

    @staticmethod
    def _allowed(face: int, request: PlanRequest, policy: Policy) -> bool:
        return (face, StepGuard.identity(policy.lengths)) not in request.blocked
