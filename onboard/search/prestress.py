"""Whether a structure has a shape to search on: a prestressed, rigid equilibrium.

On a mechanism (or with every cable slack) no actuation determines the shape, so no search can
find a policy: the greedy search (on its root), the onboard recompute and MGMC (at the neutral)
ask first and answer at once, with the reason, instead of spending their budget. Imports numpy and
the standard library.
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics.relax import Equilibrium, relax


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
        "cap": f"{what} did not reach equilibrium within the iteration cap",
    }  # fmt: skip
    return reasons.get(result.status[0], "")


def prestress_check(structure: Structure, broken: list[int], jammed: dict[int, float],
                    start: np.ndarray | None = None) -> tuple[str, str]:  # fmt: skip
    """(relaxation status, reason) of the damaged structure at neutral (jammed actuators at their
    lengths, m; continued from the shape `start` (N, 3) m when given); reason empty when usable."""
    lengths = structure.d_neutral.astype(float).copy()
    for cable, value in jammed.items():
        lengths[cable] = value
    result = relax(structure, lengths, start=start, broken=broken)
    return result.status[0], prestress_reason(result, damaged=bool(broken or jammed))
