"""Recompute policies onboard after a cable breaks or an actuator jams.

A broken cable is removed; a jammed actuator keeps its length; neither is ever actuated. Steps:

1. The damaged structure must still have a prestressed, rigid equilibrium at the neutral
   actuation, or one a single actuator makes (`onboard.search.prestress`: a mechanism at the
   neutral may be made rigid by a shortened cable); if not, every step is reported impossible,
   with the reason.
   Given the robot's current shape (`start_shape`), the equilibrium is continued from it: a
   damaged structure can have more than one.
2. The library is asked first (a cached policy for this failure set, through symmetry); a cached
   policy is re-verified (relaxed once) before it is used, and its h is the one measured then, not
   the file's. (Its lengths were checked within the cables' limits when the library loaded.)
3. Otherwise the greedy search runs within the time budget (and an optional evaluation budget)
   for the step the robot needs now: a base polygon and rotation edge, or the best step of a type.
4. The result is verified (relaxed, h ≤ 0, landing kind). A verified policy is cached in the
   library under its failure set. When none is found within the budget, the best one is returned
   with status `not_feasible` (printed "not feasible within budget"), plus the alternatives from
   the same base (other directions, other step types) that are feasible, each searched with a
   share of the budget. Statuses are codes of `onboard.core.results`; `Recomputed.label` keeps
   the words `tensegrity recompute` and the run log print.

`DEFAULT_BUDGET` fits the robot's computer: on this workstation one recompute takes tens of ms
for the six-rod and a few hundred for the twelve-rod (see `tensegrity benchmark`); a single-board
computer a few times slower still finishes well inside 2 s. Imports numpy and the standard library
(and pyyaml only through the library file).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from tensegrity_roll.onboard.core import results
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.ground import Gravity
from tensegrity_roll.onboard.physics.robust import ModelError
from tensegrity_roll.onboard.search import DEFAULT_BUDGET
from tensegrity_roll.onboard.search.greedy import GreedyResult, GreedySettings, greedy_search
from tensegrity_roll.onboard.search.prestress import prestress_check
from tensegrity_roll.policies.library import PolicyLibrary, failure_key
from tensegrity_roll.policies.policy import Policy
from tensegrity_roll.policies.verify import verify_policy

FOUND, CACHED, NOT_FEASIBLE, NO_PRESTRESS = "found", "cached", "not_feasible", "no_prestress"  # results.CODES
LABELS = {FOUND: "found", CACHED: "cached", NOT_FEASIBLE: "not feasible within budget", NO_PRESTRESS: "no prestress"}


@dataclass
class Recomputed:
    """Outcome of one recompute; `policy` is None only when the structure has no prestress.
    `status` is a code of `onboard.core.results`; `label` the words printed for it (JSON `status`)."""

    status: str
    policy: Policy | None
    evaluations: int
    seconds: float
    reason: str = ""
    alternatives: list[dict] = field(default_factory=list)
    neutral_status: str = "converged"

    @property
    def ok(self) -> bool:
        """A verified policy is at hand (found or cached)."""
        return results.code(self.status).ok

    @property
    def message(self) -> str:
        return results.message(self.status, self.reason)

    @property
    def label(self) -> str:
        """The status as `tensegrity recompute` and the run log print it ("not feasible within budget")."""
        return LABELS[self.status]


def _policy(structure: Structure, result: GreedyResult, step_type: str, broken: list[int],
            jammed: dict[int, float], status: str) -> Policy:  # fmt: skip
    return Policy.create(
        structure, step_type=step_type, base=result.base, axis=result.edge, landing=result.landing,
        lengths=result.lengths, heuristic=result.heuristic, energy=result.energy, method="recompute",
        settings={"search": "greedy", "levels": 2, "search_status": result.status, "margin": result.margin},
        evaluations=result.evaluations, seconds=result.seconds, broken=broken, jammed=jammed, status=status,
        robust_heuristic=result.robust_heuristic,
    )  # fmt: skip


def _reverified(structure: Structure, cached: Policy, gravity: Gravity | None) -> Policy | None:
    """A library's policy relaxed again: with the h measured now (m; the file's figure is not
    trusted, an edited one is replaced), or None when it no longer verifies."""
    check = verify_policy(structure, cached, gravity=gravity)
    return replace(cached, heuristic=check.heuristic) if check.ok else None


def step_type_of(structure: Structure, row: int, broken: Sequence[int] = ()) -> str:
    """The step type of a step-table row ("" if none), for the damaged structure: a closed base
    polygon with a broken edge cable is bounded by cables on two sides only, i.e. open. The one
    place that names a step after a break: `recompute` and the controller's planner both ask it."""
    table = stability.step_table(structure)
    base_kind, landing_kind = table.base_kind[row], table.neighbour_kind[row]
    if base_kind == "closed" and _has_broken_edge(structure, int(table.base[row]), broken):
        kinds = [(step.base, step.landing) for step in structure.step_types]
        base_kind = "open" if ("open", landing_kind) in kinds else base_kind
    for step in structure.step_types:
        if base_kind == step.base and landing_kind == step.landing:
            return step.name
    return ""


def _has_broken_edge(structure: Structure, face: int, broken: Sequence[int]) -> bool:
    edges = {tuple(sorted(edge)) for edge in structure.faces[face].edges()}
    return any(tuple(sorted(int(n) for n in structure.cables[c])) in edges for c in broken)


def recompute(
    structure: Structure,
    library: PolicyLibrary | None,
    *,
    step_type: str | None = None,
    base: int | None = None,
    edge: tuple[int, int] | None = None,
    broken: Sequence[int] = (),
    jammed: dict[int, float] | None = None,
    budget: float = DEFAULT_BUDGET,
    max_evaluations: int = 20_000,
    alternatives: bool = True,
    start_shape: np.ndarray | None = None,
    margin: float = 0.0,
    robust: ModelError | None = None,
    gravity: Gravity | None = None,
) -> Recomputed:
    """Find (or fetch) a verified policy for one step of the damaged robot; see the module docstring.

    `margin` (m) and `robust` set the search's goal (`greedy`): h ≤ −margin, nominal or robust;
    when the budget ends first, the best nominally feasible policy is still returned, its robust
    h recorded. `gravity`: h judged (search and verification) on the shape resting on its base under
    its weight."""
    began = time.perf_counter()
    broken, jammed = sorted(set(int(c) for c in broken)), dict(jammed or {})
    neutral_status, reason = prestress_check(structure, broken, jammed, start_shape)
    if reason:
        return Recomputed(NO_PRESTRESS, None, 1, time.perf_counter() - began, reason, neutral_status=neutral_status)
    choice = stability.step_choice(structure, step_type, base, edge)
    step_name = step_type_of(structure, int(choice.rows[0]), broken) if base is not None else choice.step_type
    key = failure_key(broken, jammed)
    if library is not None:
        candidates = [library.find(step_name, base, edge, key)] if base is not None else [  # type: ignore[arg-type]
            p for p in library.for_failures(key) if p.step_type == step_name]
        for cached in filter(None, candidates):
            verified = _reverified(structure, cached, gravity)
            if verified is not None:
                return Recomputed(CACHED, verified, 1, time.perf_counter() - began)
    settings = GreedySettings(max_evaluations=max_evaluations, time_budget=budget, margin=margin, robust=robust,
                              gravity=gravity)  # fmt: skip
    result = greedy_search(structure, choice, settings, broken=broken, jammed=jammed, start_shape=start_shape)
    evaluations = result.evaluations
    policy = _policy(structure, result, step_name, broken, jammed, "feasible")
    check = verify_policy(structure, policy, gravity=gravity) if result.feasible else None
    if check is not None and check.ok:
        if library is not None:
            library.add(policy)
        return Recomputed(FOUND, policy, evaluations, time.perf_counter() - began)
    policy = _policy(structure, result, step_name, broken, jammed, LABELS[NOT_FEASIBLE])
    why = check.reason if check is not None else f"best h {result.heuristic:+.4f} m after {evaluations} evaluations"
    found = []
    if alternatives:
        found, spent = _alternatives(structure, library, result, broken, jammed, budget, max_evaluations,
                                     start_shape, settings)  # fmt: skip
        evaluations += spent
    return Recomputed(NOT_FEASIBLE, policy, evaluations, time.perf_counter() - began, why, found)


def _alternatives(
    structure: Structure, library: PolicyLibrary | None, result: GreedyResult,
    broken: list[int], jammed: dict[int, float], budget: float, max_evaluations: int,
    start_shape: np.ndarray | None = None, settings: GreedySettings | None = None,
) -> tuple[list[dict], int]:
    """Feasible steps from the same base (other edges, other step types), each with a budget share."""
    table = stability.step_table(structure)
    base = result.base
    rows = [int(r) for r in np.nonzero(table.base == base)[0] if r != result.row and step_type_of(structure, int(r))]
    found, spent = [], 0
    if not rows:
        return found, spent
    share = replace(settings or GreedySettings(), max_evaluations=max(1, max_evaluations // len(rows)),
                    time_budget=budget / len(rows))
    for row in rows:
        step = step_type_of(structure, int(row), broken)
        single = stability.StepChoice(np.array([row]), step, structure.step_type(step).landing)
        attempt = greedy_search(structure, single, share, broken=broken, jammed=jammed, start_shape=start_shape)
        spent += attempt.evaluations
        if attempt.feasible:
            policy = _policy(structure, attempt, step, broken, jammed, "feasible")
            if verify_policy(structure, policy, gravity=share.gravity).ok:
                if library is not None:
                    library.add(policy)
                found.append({"step_type": step, "base": list(structure.faces[base].nodes),
                              "axis": list(attempt.edge), "heuristic": attempt.heuristic,
                              "robust_heuristic": attempt.robust_heuristic,
                              "evaluations": attempt.evaluations})  # fmt: skip
    return found, spent


def recompute_directions(
    structure: Structure, library: PolicyLibrary | None, base: int, broken: list[int],
    jammed: dict[int, float] | None = None, budget: float = DEFAULT_BUDGET,
) -> list[Recomputed]:
    """Every rolling direction from `base` (for the robot's idle time), cached in the library."""
    table = stability.step_table(structure)
    results = []
    for row in np.nonzero(table.base == base)[0]:
        if not step_type_of(structure, int(row)):
            continue
        results.append(recompute(structure, library, base=base, edge=(int(table.a[row]), int(table.b[row])),
                                 broken=broken, jammed=jammed, budget=budget, alternatives=False))  # fmt: skip
    return results
