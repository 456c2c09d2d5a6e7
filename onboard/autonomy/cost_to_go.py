"""Cost to go: what the planner believes each rest costs to reach the goal from, learned as it rolls.

A greedy choice (the step that heads most toward the goal) can trap the robot: after the six-rod's
0-4 broke in the dynamic world, the way on from [1, 7, 10] toward the goal has no policy (7-10,
best h +0.047 m), the only other step leads back to [1, 10, 8], whose best step leads to [1, 7, 10]
again — ten successful steps, back and forth over 1-10, no progress. The planner therefore ranks
candidate steps as a real-time search does (Korf's LRTA*, 1990; with the outcomes of steps learned
as in min-max LRTA*, Koenig and Simmons 1998, since a step may land elsewhere than planned):

* a step's value is its length plus the cost to go from the rest it lands on — the straight-line
  distance to the goal until learned — or, once the step was taken from this rest, at least its
  length plus the cost to go from where it really ended (back on the same rest after a failed
  step, two faces further after an over-roll);
* when the robot takes a step, the rest it leaves learns the value of that best step; when the
  step ends, the step learns what it cost.

Values only rise. A rest every way out of which leads back gets dearer at each visit, and so does a
step that keeps landing where it was not planned to, until another way is cheaper: the robot does
not go round the same loop for ever; in a finite set of rests where steps can be undone it reaches
the goal, or tries every way there is. The straight line never exceeds the true cost, and a
broken cable only makes true costs higher, so what was learned stays valid after a failure.

A rest is the face the robot lies on at a place on the ground: two are the same when their faces
are and their centres of mass lie within `RADIUS` of each other (the odometry puts a robot back
where it was to well within that: measured 1e-15 m on a back-and-forth). A step is a rest and a
rotation edge. Immutable: the controller replaces its `CostToGo` at each `learn` and hands the
planner a snapshot. Units: m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RADIUS = 0.05  # m: two rests on the same face this close are one
REST = frozenset()  # the "edge" of a rest's own entry


@dataclass(frozen=True)
class CostToGo:
    """`goal` (x, y) m; `learned` ((face, edge, x, y, value m), ...): `edge` REST for a rest's cost
    to go, a rotation edge's two nodes for a step's value."""

    goal: tuple[float, float]
    learned: tuple[tuple[int, frozenset[int], float, float, float], ...] = ()

    def estimate(self, face: int, position: np.ndarray) -> float:
        """m: the cost to go from `face` at ground position `position` ((2,) or (3,) m)."""
        straight = float(np.hypot(self.goal[0] - position[0], self.goal[1] - position[1]))
        return max(straight, self.step_value(face, position, REST))

    def step_value(self, face: int, position: np.ndarray, edge: frozenset[int]) -> float:
        """m: what the step from `face` at `position` over `edge` was learned to cost (0 unknown)."""
        return max([v for f, e, x, y, v in self.learned if self._same(f, e, x, y, face, edge, position)], default=0.0)

    def learn(self, face: int, position: np.ndarray, value: float, edge: frozenset[int] = REST) -> CostToGo:
        """A new `CostToGo` in which the rest (`face`, `position`) — or its step over `edge` — costs
        at least `value` m."""
        known = self.estimate(face, position) if edge == REST else self.step_value(face, position, edge)
        if value <= known:
            return self
        kept = tuple(entry for entry in self.learned if not self._same(*entry[:4], face, edge, position))
        return CostToGo(self.goal, (*kept, (face, frozenset(edge), float(position[0]), float(position[1]),
                                            float(value))))  # fmt: skip

    @staticmethod
    def _same(f: int, e: frozenset[int], x: float, y: float, face: int, edge: frozenset[int],
              position: np.ndarray) -> bool:  # fmt: skip
        return f == face and e == edge and float(np.hypot(x - position[0], y - position[1])) <= RADIUS
