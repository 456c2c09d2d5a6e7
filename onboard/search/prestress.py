"""Whether a structure has a shape to search on: a prestressed, rigid equilibrium.

A damaged structure that is a mechanism (or has every cable slack) at its start lengths may still
be made rigid by its actuators: a cable shortened takes up the slack a broken one left (six-rod,
0-4 and 0-5 broken: a mechanism at the neutral, rigid with 12 of the 22 one-cable moves). So the
start is "usable" when it is a prestressed, rigid equilibrium itself or when one of its one-step
neighbours is: every free actuator moved, alone, to either of its limits (`neighbours_rigid`,
2 × free cables relaxations in one batch). When neither, no search can start anywhere: the greedy
search (on its root), the onboard recompute and MGMC (at the neutral) ask first and answer at once,
with the reason, instead of spending their budget. A relaxation that diverged or stopped at its
cap is not usable either. Imports numpy and the standard library.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics.relax import Equilibrium, RelaxSettings, relax

LOOSE = ("slack", "mechanism")  # a start the actuators may still make rigid (see the module docstring)


def prestress_reason(result: Equilibrium, damaged: bool = True) -> str:
    """Why the first shape of `result` (relaxed with the rigidity check on) is no prestressed,
    rigid equilibrium, in words; "" when it is one. `damaged`: a cable is broken or jammed (the
    words say "the damaged structure")."""
    what = "the damaged structure" if damaged else "the structure"
    reasons = {
        "slack": f"no cable carries tension: {what} has no prestress, so its shape is not determined",
        "mechanism": f"{what} is a mechanism (smallest stiffness {result.min_stiffness[0]:.2e} N/m), "
                     "so the actuators do not determine its shape",
        "diverged": f"the relaxation of {what} diverged",
        "cap": f"{what} did not reach equilibrium ({result.reason[0] if result.reason else 'iteration cap'})",
    }  # fmt: skip
    return reasons.get(result.status[0], "")


def neighbours_rigid(structure: Structure, lengths: np.ndarray, start: np.ndarray, broken: list[int],
                     frozen: Iterable[int], settings: RelaxSettings | None = None) -> int:  # fmt: skip
    """How many of the start's one-step neighbours are prestressed, rigid equilibria: `lengths` (C,) m
    with one free cable (not broken, not in `frozen`) moved to its `d_min` or its `d_max`, relaxed
    from `start` (N, 3) m in one batch with the rigidity check on (`settings`, else the defaults)."""
    fixed = set(broken) | set(frozen)
    free = [c for c in range(structure.n_cables) if c not in fixed]
    batch = np.tile(lengths, (2 * len(free), 1))
    for row, cable in enumerate(free):
        batch[2 * row, cable], batch[2 * row + 1, cable] = structure.d_min[cable], structure.d_max[cable]
    rigid = replace(settings or RelaxSettings(), check_rigidity=True)
    result = relax(structure, batch, start=start, broken=broken, settings=rigid)
    return int(np.count_nonzero(np.asarray(result.status) == "converged"))


def usable_reason(structure: Structure, result: Equilibrium, lengths: np.ndarray, broken: list[int],
                  frozen: Iterable[int], damaged: bool, settings: RelaxSettings | None = None) -> str:  # fmt: skip
    """"" when the start `result` (one shape at `lengths` (C,) m, relaxed with the rigidity check on)
    can be searched from: itself a prestressed, rigid equilibrium, or loose with a rigid one-step
    neighbour (`neighbours_rigid`); else why not, in words."""
    reason = prestress_reason(result, damaged)
    if reason and result.status[0] in LOOSE:
        if neighbours_rigid(structure, lengths, result.positions[0], broken, frozen, settings):
            return ""
        reason += ", and no actuator moved alone to either of its limits makes it rigid"
    return reason


def prestress_check(structure: Structure, broken: list[int], jammed: dict[int, float],
                    start: np.ndarray | None = None) -> tuple[str, str]:  # fmt: skip
    """(relaxation status, reason) of the damaged structure at neutral (jammed actuators at their
    lengths, m; continued from the shape `start` (N, 3) m when given); reason empty when usable
    (`usable_reason`: the neutral, or one of its one-step neighbours, prestressed and rigid)."""
    lengths = structure.d_neutral.astype(float).copy()
    for cable, value in jammed.items():
        lengths[cable] = value
    result = relax(structure, lengths, start=start, broken=broken)
    return result.status[0], usable_reason(structure, result, lengths, broken, jammed, bool(broken or jammed))
