"""Greedy best-first search for an actuation policy (paper, "Greedy search method").

The search starts from the neutral actuation (with jammed actuators at their stuck length). A
search node is a set of actuator moves; expanding a node moves one more actuator group (one
cable, or a mirror pair in symmetric mode) from neutral to one of its other levels. All children
of an expansion are relaxed in one batch, warm-started from the parent's shape. The next node to
expand is the one with the smallest heuristic among all generated so far; the search stops at
the first expansion that yields a child with h ≤ 0 (the best such child).

Levels: with `levels=2` (binary, as the paper) an actuator at d_max may retract to d_min, one at
d_min may extend to d_max, and one in between may go to either — this is what lets the
twelve-rod (neutral 0.12 m in [0.08, 0.16] m) make DP steps at all. `levels=k` offers k evenly
spaced lengths in [d_min, d_max].

Margin and robustness: a child is a goal when its objective is ≤ −`margin` m, the objective
being its effective h, or with `robust` (a `ModelError`) its robust h (`onboard.physics.robust`:
the worst h over a batch of perturbed models, evaluated only for children whose nominal h
already meets the margin, so the search still ranks by the cheap nominal h). A goal candidate
that fails stays in the frontier; the search goes deeper.

Gravity (`gravity`, off by default): h is judged on the shapes resting on their base under their
weight (`onboard.physics.ground`); the robust h stays the gravity-free model's.

Landing hold (`hold`, m, off by default): a goal must also rest on its landing face with the
policy's shape held there, its centre of mass at least `hold` inside the face under its weight
(`onboard.physics.landing_hold`).

Budgets: `max_evaluations` (relaxations) and `time_budget` (s). The search is anytime: when a
budget runs out it returns the best node found, with status "evaluations" or "time". An expansion
relaxes its children `EXPANSION_CHUNK` at a time and checks the time budget between batches, so
a large expansion (many `levels`) stops on time too, keeping the children it relaxed. Broken and
jammed cables are never actuated.

No prestress: the root (the start actuation) is relaxed with the rigidity check on. When it is no
prestressed, rigid equilibrium and none of its one-step neighbours is one either (a mechanism or
every cable slack, e.g. enough broken cables that no actuation determines the shape; or no
equilibrium reached), no actuation is searched: the result is the root at once, with status
"no_prestress" and the reason (`onboard.search.prestress`, the recompute's own rule; the
neighbours' relaxations count as evaluations). A loose root with a rigid neighbour is searched
from, but is never a goal itself. Imports numpy and the standard library only.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from tensegrity_roll.onboard.core import results
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground, landing_hold, stability
from tensegrity_roll.onboard.physics.relax import Equilibrium, RelaxSettings, relax
from tensegrity_roll.onboard.physics.robust import ModelError, robust_heuristic
from tensegrity_roll.onboard.search.prestress import LOOSE, usable_reason

# Onboard search accuracy, from `tensegrity tradeoff six-rod`: 1e-4 N keeps cable lengths within
# ~1e-7 m and h within ~1e-7 m of a 1e-11 N reference, and is the fastest such setting.
# The mechanism check runs only on a candidate goal (see `_rigid_goal`), not on every expansion.
SEARCH_RELAX = RelaxSettings(tol=1e-4, check_rigidity=False)


@dataclass(frozen=True)
class GreedySettings:
    """Search options; see the module docstring."""

    levels: int = 2
    max_evaluations: int = 20_000
    time_budget: float | None = None  # s
    symmetric: bool = False  # twelve-rod: mirror pairs move together
    relax: RelaxSettings = SEARCH_RELAX
    margin: float = 0.0  # m: a goal's objective must be at most −margin
    robust: ModelError | None = None  # the objective is the robust h under these model errors
    gravity: ground.Gravity | None = None  # h judged on the shapes resting on their base under weight
    hold: float | None = None  # m: a goal's held shape must rest on its landing face (`landing_hold`)

    def as_dict(self) -> dict:
        found = {"levels": self.levels, "max_evaluations": self.max_evaluations,
                 "time_budget": self.time_budget, "symmetric": self.symmetric, "tol": self.relax.tol}  # fmt: skip
        if self.margin:
            found["margin"] = self.margin
        if self.robust is not None:
            found["robust"] = self.robust.as_dict()
        if self.gravity is not None:
            found["gravity"] = dict(vars(self.gravity))
        if self.hold is not None:
            found["hold"] = self.hold
        return found


@dataclass
class GreedyResult:
    """The policy found (or the best so far) and how the search went."""

    lengths: np.ndarray  # (C,) m, robot cable order
    moved: list[int]  # cable indices whose length differs from the start
    heuristic: float  # m
    row: int  # step-table row (base, edge) of that heuristic
    base: int  # face index
    edge: tuple[int, int]
    landing: int  # landing face index (-1 when no face)
    energy: float  # J, potential energy above the neutral's
    evaluations: int  # relaxations run
    expansions: int
    seconds: float
    status: str  # found | evaluations | time | exhausted | no_prestress
    equilibrium: Equilibrium = field(repr=False)
    robust_heuristic: float | None = None  # m, when the search was robust (the worst case)
    margin: float = 0.0  # m, asked for
    gravity: bool = False  # h was judged on the shape resting on its base under its weight
    reason: str = ""  # no_prestress: why the root is no prestressed, rigid equilibrium

    @property
    def feasible(self) -> bool:
        """The nominal model tips (h ≤ 0)."""
        return self.heuristic <= 0

    @property
    def ok(self) -> bool:
        """The search met its goal (status `found`; `onboard.core.results`)."""
        return results.code(self.status).ok

    @property
    def message(self) -> str:
        evaluations = f"{self.evaluations} evaluation{'s' * (self.evaluations != 1)}"
        detail = self.reason or f"best h {self.heuristic:+.4f} m after {evaluations}"
        return results.message(self.status, detail)

    @property
    def objective(self) -> float:
        """m: the robust h when computed, else the nominal h."""
        return self.heuristic if self.robust_heuristic is None else self.robust_heuristic

    @property
    def meets_margin(self) -> bool:
        """The objective is at most −margin (what the search was asked for)."""
        return self.objective <= -self.margin


# Levels are evenly spaced lengths in [d_min, d_max]; 101 is a 1 mm step on the six-rod's 0.1 m range,
# finer than its actuators repeat, and an expansion relaxes (levels − 1) children per free actuator.
MAX_LEVELS = 101


def length_levels(structure: Structure, levels: int) -> list[np.ndarray]:
    """Per cable, the lengths (m) an actuator may move to from its neutral."""
    if not 2 <= levels <= MAX_LEVELS:
        raise TensegrityError(f"levels must be at least 2 and at most {MAX_LEVELS}, got {levels}")
    options = []
    for c in range(structure.n_cables):
        grid = np.linspace(structure.d_min[c], structure.d_max[c], levels)
        keep = np.abs(grid - structure.d_neutral[c]) > 1e-12
        options.append(grid[keep])
    return options


def actuator_groups(
    structure: Structure, frozen: set[int], mirror: tuple[int, ...] | None
) -> list[tuple[int, ...]]:
    """Cables that move together: singletons, or orbits of a node mirror; frozen cables left out."""
    groups, seen = [], set()
    for c, (i, j) in enumerate(structure.cables):
        if c in seen or c in frozen:
            continue
        group = {c}
        if mirror:
            group.add(structure.cable_index(mirror[i], mirror[j]))
        if group & frozen:
            continue
        seen |= group
        groups.append(tuple(sorted(group)))
    return groups


def _evaluate(
    structure: Structure, lengths: np.ndarray, start: np.ndarray, choice: stability.StepChoice,
    broken: list[int], settings: RelaxSettings, gravity: ground.Gravity | None = None,
) -> tuple[Equilibrium, np.ndarray, np.ndarray]:
    return _scored(structure, relax(structure, lengths, start=start, broken=broken, settings=settings), choice,
                   gravity, broken, settings.tol)  # fmt: skip


def _scored(structure: Structure, result: Equilibrium, choice: stability.StepChoice,
            gravity: ground.Gravity | None = None, broken: list[int] | None = None,
            tol: float = 1e-6) -> tuple[Equilibrium, np.ndarray, np.ndarray]:  # fmt: skip
    """(result, h (B,) m with inf where not converged, step-table rows (B,)); with `gravity`, h
    judged on the shapes resting on their base under weight (`ground.best_step`)."""
    h, rows, result = ground.best_step(structure, result, choice, gravity, broken=broken, tol=tol)
    return result, np.where(result.converged, h, np.inf), rows


def _rigid_goal(structure: Structure, lengths: np.ndarray, positions: np.ndarray, broken: list[int]) -> bool:
    """A candidate goal must be a rigid, prestressed equilibrium (checked once, not per expansion)."""
    return relax(structure, lengths, start=positions, broken=broken).status[0] == "converged"


def greedy_search(
    structure: Structure,
    choice: stability.StepChoice,
    settings: GreedySettings | None = None,
    *,
    broken: list[int] | None = None,
    jammed: dict[int, float] | None = None,
    mirror: tuple[int, ...] | None = None,
    start_lengths: np.ndarray | None = None,
    start_shape: np.ndarray | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> GreedyResult:
    """Best-first search for lengths that put the GCoM over a rotation edge (h ≤ 0).

    `start_shape` (N, 3) m: the robot's current shape, to continue the neutral equilibrium from.
    `clock` (s): what the time budget and the reported seconds are measured on."""
    settings = settings or GreedySettings()
    began = clock()

    def spent() -> float:
        return clock() - began

    def out_of_time() -> bool:
        return settings.time_budget is not None and spent() >= settings.time_budget

    broken = sorted(set(broken or []))
    jammed = dict(jammed or {})
    base_lengths = structure.d_neutral.astype(float).copy() if start_lengths is None else start_lengths.copy()
    for cable, value in jammed.items():
        base_lengths[cable] = value
    options = length_levels(structure, settings.levels)
    groups = actuator_groups(structure, set(broken) | set(jammed), mirror if settings.symmetric else None)
    # the neutral the robot really has: continued from `start_shape` (its current shape) when given,
    # since a damaged structure can have more than one equilibrium
    rigid = replace(settings.relax, check_rigidity=True)  # the root: a mechanism ends the search at once
    neutral = relax(structure, structure.d_neutral, start=start_shape, broken=broken, settings=rigid)
    settled = neutral.converged[0] or neutral.status[0] in ("slack", "mechanism")  # no more to relax there
    if settled and np.array_equal(base_lengths, structure.d_neutral):  # the root is the neutral
        first = neutral
    else:
        first = relax(structure, base_lengths, start=neutral.positions[0], broken=broken, settings=rigid)
    loose = first.status[0] in LOOSE  # a mechanism or slack root: searched only if a neighbour is rigid
    reason = usable_reason(structure, first, base_lengths, broken, jammed, bool(broken or jammed), settings.relax)
    root, h_root, row_root = _scored(structure, first, choice, None if reason or loose else settings.gravity,
                                     broken, settings.relax.tol)  # fmt: skip
    evaluations = 1 + (2 * (structure.n_cables - len(set(broken) | set(jammed))) if loose else 0)
    counter = 0
    goal = _Goal(structure, choice, settings, broken, jammed)
    # a loose root searched from is no answer itself: any child that tips is better than it
    best = (np.inf if loose and not reason else float(h_root[0]), base_lengths, root, int(row_root[0]))
    frontier = [(float(h_root[0]), counter, (), root.positions[0])]
    seen = {()}
    expansions, status = 0, "exhausted"
    if reason:
        status = "no_prestress"
        frontier = []
    elif not loose and goal.met(best[0], best[3], root, 0):  # a loose root's shape is not determined: no goal
        status = "found"
        frontier = []
    while frontier:
        if out_of_time():
            status = "time"
            break
        remaining = settings.max_evaluations - evaluations
        if remaining <= 0:
            status = "evaluations"
            break
        _, _, moves, positions = heapq.heappop(frontier)
        moved_groups = {g for g, _ in moves}
        children = []
        for g, group in enumerate(groups):
            if g in moved_groups:
                continue
            for level in range(len(options[group[0]])):
                state = tuple(sorted((*moves, (g, level))))
                if state not in seen:
                    seen.add(state)
                    children.append(state)
        if not children:
            continue
        children = children[:remaining]
        lengths = np.tile(_moved_lengths(base_lengths, moves, groups, options), (len(children), 1))
        for row, state in enumerate(children):
            g, level = next(move for move in state if move[0] not in moved_groups)  # the one new move
            for cable in groups[g]:
                lengths[row, cable] = options[cable][level]
        batch = _Children(structure, lengths, positions, choice, broken, settings, out_of_time)
        children, lengths, h, rows = children[: len(batch.h)], lengths[: len(batch.h)], batch.h, batch.rows
        evaluations += len(children)
        expansions += 1
        for k, state in enumerate(children):
            if np.isfinite(h[k]):
                counter += 1
                heapq.heappush(frontier, (float(h[k]), counter, state, batch.positions[k]))
        for k in np.argsort(h, kind="stable"):
            if h[k] > 0 or _rigid_goal(structure, lengths[k], batch.positions[k], broken):
                break
            h[k] = np.inf  # h ≤ 0 but a mechanism: its shape is not determined, not a goal
        k = int(np.argmin(h))
        if h[k] < best[0]:
            best = (float(h[k]), lengths[k], batch.one(k), int(rows[k]))
        hit = next((int(j) for j in np.argsort(h, kind="stable")[:GOAL_CHECKS]
                    if goal.met(float(h[j]), int(rows[j]), batch.one(int(j)), 0)), None)  # fmt: skip
        if hit is not None:
            best = (float(h[hit]), lengths[hit], batch.one(hit), int(rows[hit]))
            status = "found"
            break
        if batch.cut_short:
            status = "time"
            break
    return _result(structure, choice, best, neutral, evaluations, expansions, spent(), status, base_lengths,
                   broken, goal, reason)


EXPANSION_CHUNK = 256  # children relaxed in one batch; the time budget is checked between batches


class _Children:
    """One expansion's children relaxed and scored `EXPANSION_CHUNK` at a time, until every one is or
    `out_of_time()` says the time budget is spent (then only the first ones: `cut_short`)."""

    def __init__(self, structure: Structure, lengths: np.ndarray, start: np.ndarray, choice: stability.StepChoice,
                 broken: list[int], settings: GreedySettings, out_of_time: Callable[[], bool]) -> None:  # fmt: skip
        self.parts: list[Equilibrium] = []
        h, rows = [], []
        for first in range(0, lengths.shape[0], EXPANSION_CHUNK):
            if self.parts and out_of_time():
                break
            result, part_h, part_rows = _evaluate(structure, lengths[first : first + EXPANSION_CHUNK], start, choice,
                                                  broken, settings.relax, settings.gravity)  # fmt: skip
            self.parts.append(result)
            h.append(part_h)
            rows.append(part_rows)
        self.h, self.rows = np.concatenate(h), np.concatenate(rows)  # (B,) m, (B,) step-table rows
        self.positions = np.concatenate([part.positions for part in self.parts])  # (B, N, 3) m
        self.cut_short = len(self.h) < lengths.shape[0]

    def one(self, k: int) -> Equilibrium:
        """Child `k`'s shape as a batch of one."""
        return self.parts[k // EXPANSION_CHUNK].take([k % EXPANSION_CHUNK])


def _moved_lengths(base_lengths: np.ndarray, moves: tuple, groups: list[tuple[int, ...]],
                   options: list[np.ndarray]) -> np.ndarray:  # fmt: skip
    """(C,) m: the start lengths with the groups of `moves` ((group, level) pairs) moved."""
    lengths = base_lengths.copy()
    for g, level in moves:
        for cable in groups[g]:
            lengths[cable] = options[cable][level]
    return lengths


GOAL_CHECKS = 4  # children per expansion whose robust h is computed, best nominal first


class _Goal:
    """The goal test: objective ≤ −margin (see the module docstring); remembers robust h."""

    def __init__(self, structure: Structure, choice: stability.StepChoice, settings: GreedySettings,
                 broken: list[int], jammed: dict[int, float]) -> None:  # fmt: skip
        self.structure, self.choice, self.settings = structure, choice, settings
        self.broken, self.jammed = broken, jammed
        self.accepted: float | None = None  # robust h of the goal accepted

    def robust(self, one: Equilibrium, row: int) -> float | None:
        """Robust h of one equilibrium over step `row` (None when the search is not robust)."""
        if self.settings.robust is None:
            return None
        single = stability.StepChoice(np.array([row]), self.choice.step_type, self.choice.landing_kind)
        return float(robust_heuristic(self.structure, one, single, self.settings.robust,
                                      broken=self.broken, jammed=self.jammed).robust[0])  # fmt: skip

    def met(self, h: float, row: int, result: Equilibrium, k: int) -> bool:
        """Shape `k` of `result`, whose h over its best step (step-table `row`) is `h` m, is a goal."""
        margin = self.settings.margin
        if not h <= -margin:
            return False
        one = result.take([k])
        if self.settings.hold is not None and not landing_hold.holds(
                self.structure, one, np.array([row]), self.settings.hold, broken=self.broken)[0]:
            return False
        if self.settings.robust is None:
            return True
        robust = self.robust(one, row)
        if robust is not None and robust <= -margin:
            self.accepted = robust
            return True
        return False


def _result(
    structure: Structure, choice: stability.StepChoice, best: tuple, neutral: Equilibrium,
    evaluations: int, expansions: int, seconds: float, status: str, base_lengths: np.ndarray,
    broken: list[int], goal: _Goal, reason: str = "",
) -> GreedyResult:
    h, lengths, equilibrium, row = best
    robust = goal.accepted if status == "found" and goal.accepted is not None else goal.robust(equilibrium, row)
    table = stability.step_table(structure)
    landed = stability.landing(structure, equilibrium.positions, np.array([row]))
    moved = [int(c) for c in np.nonzero(np.abs(lengths - base_lengths) > 1e-12)[0] if c not in broken]
    return GreedyResult(
        lengths=np.asarray(lengths, dtype=float),
        moved=moved,
        heuristic=h,
        row=row,
        base=int(table.base[row]),
        edge=(int(table.a[row]), int(table.b[row])),
        landing=int(landed.face[0, 0]),
        energy=float(equilibrium.energy[0] - neutral.energy[0]),
        evaluations=evaluations,
        expansions=expansions,
        seconds=seconds,
        status=status,
        equilibrium=equilibrium,
        robust_heuristic=robust,
        margin=goal.settings.margin,
        gravity=goal.settings.gravity is not None,
        reason=reason,
    )
