"""Step guard: what the controller does about steps that fail, so that it never loops.

Pure bookkeeping, no I/O; the controller reports what happened and asks what to do next.

* **A failed step** is a step whose tip does not complete: no tip at the policy, a tip that
  times out without a strike, or a landing back on the base it started from. `failed` counts
  it and returns what to try next on that edge: the first failure of an edge asks for a replan
  with a larger margin (`margin_step` more than the policy had, robust), the second marks the
  edge failed for this failure set so that the planner takes another edge.
* **No repetition**: `allowed` refuses a policy that has been commanded on the same base twice
  in a row already (whatever the outcome), so the same policy is never sent three times running.
* **Cycles**: `tipped_again` counts RECOVER → ROTATE re-entries ("chained" tips) since the last
  landing on a new face; at `cycle_limit` the cycle is cut (the caller holds the neutral and
  treats the step as failed), and after `cycle_faults` cut cycles the run ends in FAULT.
"""

from __future__ import annotations

from dataclasses import dataclass, field

REPLAN, OTHER_EDGE = "replan with a larger margin", "another edge"


@dataclass
class StepGuard:
    margin_step: float = 0.003  # m added to the margin for the replan of a failed edge
    max_repeats: int = 2  # the same policy on the same base at most this many times in a row
    cycle_limit: int = 2  # RECOVER → ROTATE re-entries without a new landing before the cycle is cut
    cycle_faults: int = 3  # cut cycles before the run ends in FAULT
    failed_steps: int = 0
    cycles_cut: int = 0
    failed_edges: set[tuple] = field(default_factory=set)  # (base, frozenset(edge), failure key)
    margins: dict[tuple, float] = field(default_factory=dict)  # per edge key: the margin to ask for
    _history: list[tuple] = field(default_factory=list)  # (base, policy identity) of each command
    _chained: int = 0

    @staticmethod
    def identity(lengths: tuple[float, ...] | list[float]) -> tuple[int, ...]:
        """A policy's identity: its lengths to 10 µm (the wire's step)."""
        return tuple(round(v * 1e5) for v in lengths)

    def allowed(self, base: int, lengths: tuple[float, ...] | list[float]) -> bool:
        """False when this policy was already commanded on this base `max_repeats` times in a row."""
        return (base, self.identity(lengths)) not in self.blocked()

    def blocked(self) -> frozenset[tuple[int, tuple[int, ...]]]:
        """(base, policy identity) pairs `allowed` refuses now (for the planner's request)."""
        recent = self._history[-self.max_repeats:]
        if len(recent) == self.max_repeats and all(entry == recent[0] for entry in recent):
            return frozenset({recent[0]})
        return frozenset()

    def commanded(self, base: int, lengths: tuple[float, ...] | list[float]) -> None:
        self._history.append((base, self.identity(lengths)))
        del self._history[: -self.max_repeats - 1]

    def failed(self, edge: tuple, margin: float) -> str:
        """Count a failed step over `edge` (base, frozenset(axis), failure key) whose policy had
        `margin` m; REPLAN (with `margin_for(edge)`) the first time, OTHER_EDGE after."""
        self.failed_steps += 1
        if edge in self.margins:
            self.failed_edges.add(edge)
            return OTHER_EDGE
        self.margins[edge] = max(margin, 0.0) + self.margin_step
        return REPLAN

    def margin_for(self, edge: tuple) -> float:
        """m: the margin a plan over `edge` must keep (0 until the edge has failed)."""
        return self.margins.get(edge, 0.0)

    def landed_elsewhere(self) -> None:
        """The robot landed on a new face: the chain of re-entries starts again."""
        self._chained = 0

    def tipped_again(self) -> bool:
        """Count a RECOVER → ROTATE re-entry; True when the cycle must be cut now."""
        self._chained += 1
        if self._chained >= self.cycle_limit:
            self._chained = 0
            self.cycles_cut += 1
            return True
        return False

    @property
    def give_up(self) -> bool:
        """Too many cut cycles: the run ends in FAULT."""
        return self.cycles_cut >= self.cycle_faults
