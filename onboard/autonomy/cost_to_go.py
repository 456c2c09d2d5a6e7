"""Cost to go: what the planner believes each rest costs to reach the goal from, learned as it rolls.

A greedy choice (the step that heads most toward the goal) can trap the robot: after the six-rod's
0-4 broke in the dynamic world, the way on from [1, 7, 10] toward the goal has no policy (7-10,
best h +0.047 m), the only other step leads back to [1, 10, 8], whose best step leads to [1, 7, 10]
again — ten successful steps, back and forth over 1-10, no progress. The planner therefore ranks
candidate steps as a real-time search does (LRTA*, Korf 1990), with the outcomes of steps learned
as min-max LRTA* (Koenig and Simmons 1998) does, since a step may land elsewhere than planned:

* a step's value is its own cost (its length, more for a later step type) plus the cost to go
  from the rest it lands on — the straight-line distance to the goal circle until learned — or,
  once the step was taken from this rest and landed, at least its cost plus the cost to go from
  where it really ended (two faces further after an over-roll, elsewhere after a landing on
  another face); a step that does not tip is the step guard's (replanned with a margin, then
  given up), not learned here;
* when the robot takes a step, the rest it leaves learns the value of that best step; when a step
  that landed ends, the step learns what it cost.

Values only rise. A rest every way out of which leads back gets dearer at each visit, and so does
a step that keeps landing where it was not planned to, until another way is cheaper. Caveats: only
the outcomes seen count (not every outcome a step could have, as min-max LRTA* assumes), rests are
places on a continuous ground, not a finite set, and a learned value is a bound only as good as the
search behind it — a value raised while the step guard skipped an edge, or a recompute ran out of
its budget, may be higher than the true cost. So there is no proof of reaching the goal; what holds
is that no loop of the same rests is taken at the same values twice.

A `Rest` is the faces of the support the robot lies on (one face, or the faces a sagging robot lies
on at once: `rest_normals`) and where on the ground its centre of mass is. Two rests are one when
they share a face and lie within `RADIUS` of each other: the odometry puts a robot back where it was
(1e-15 m measured on a back-and-forth), but the two faces of a two-face rest seat it 0.125 m apart
(the broken six-rod's 1-10-7-3), while a step moves it 0.19–0.29 m, onto other faces. Immutable:
the controller replaces its `CostToGo` at each `learn` and hands the planner a snapshot. Units: m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

RADIUS = 0.15  # m: two rests sharing a face this close are one (module docstring)
NO_EDGE: frozenset[int] = frozenset()  # the edge of a rest's own entry


class Rest(NamedTuple):
    faces: frozenset[int]  # the faces of the support the robot lies on
    position: np.ndarray  # (2,) or (3,) m: the ground projection of its centre of mass


class Learned(NamedTuple):
    faces: frozenset[int]
    edge: frozenset[int]  # NO_EDGE: the rest's cost to go; else the step over that edge
    x: float  # m
    y: float  # m
    value: float  # m


@dataclass(frozen=True)
class CostToGo:
    """`goal` (x, y) m, reached within `goal_radius` m; `learned` what was learned, indexed per face."""

    goal: tuple[float, float]
    goal_radius: float = 0.0
    learned: tuple[Learned, ...] = ()
    _by_face: dict[int, tuple[int, ...]] = field(default_factory=dict, repr=False, compare=False)

    def estimate(self, rest: Rest) -> float:
        """m: the cost to go from `rest`."""
        straight = math.hypot(self.goal[0] - rest.position[0], self.goal[1] - rest.position[1])
        return max(straight - self.goal_radius, 0.0, self.step_value(rest, NO_EDGE))

    def step_value(self, rest: Rest, edge: frozenset[int]) -> float:
        """m: what the step from `rest` over `edge` was learned to cost (0 when unknown)."""
        return max((self.learned[k].value for k in self._matches(rest, edge)), default=0.0)

    def learn(self, rest: Rest, value: float, edge: frozenset[int] = NO_EDGE) -> CostToGo:
        """A new `CostToGo` in which `rest` — or its step over `edge` — costs at least `value` m:
        the entries it matches are raised in place, or a new one is added."""
        if not all(math.isfinite(v) for v in (value, *rest.position[:2])):
            return self  # nothing to learn from a value or a place that is not a number
        matches = self._matches(rest, edge)
        if matches:
            learned = list(self.learned)
            for k in matches:
                learned[k] = learned[k]._replace(value=max(learned[k].value, value))
            return CostToGo(self.goal, self.goal_radius, tuple(learned), self._by_face)
        entry = Learned(frozenset(rest.faces), frozenset(edge), float(rest.position[0]), float(rest.position[1]),
                        float(value))  # fmt: skip
        index = len(self.learned)
        by_face = dict(self._by_face)
        for face in entry.faces:
            by_face[face] = (*by_face.get(face, ()), index)
        return CostToGo(self.goal, self.goal_radius, (*self.learned, entry), by_face)

    def _matches(self, rest: Rest, edge: frozenset[int]) -> list[int]:
        x, y = float(rest.position[0]), float(rest.position[1])
        found = {k for face in rest.faces for k in self._by_face.get(face, ())}
        return sorted(k for k in found if self.learned[k].edge == edge
                      and math.hypot(self.learned[k].x - x, self.learned[k].y - y) <= RADIUS)  # fmt: skip
