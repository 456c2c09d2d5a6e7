"""Check a policy by relaxing it: it must reach equilibrium, tip over its edge and land as intended."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tensegrity_roll.onboard.core import results
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground, stability
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax
from tensegrity_roll.onboard.physics.robust import ModelError, robust_heuristic
from tensegrity_roll.policies.policy import Policy
from tensegrity_roll.policies.symmetry import symmetry_group


@dataclass(frozen=True)
class PolicyCheck:
    ok: bool
    heuristic: float  # m, for the policy's own base and edge
    landing: int  # face index reached by tipping, -1 if none
    status: str  # a code of onboard.core.results: verified | relaxation_failed | not_resting | does_not_tip | ...
    reason: str  # empty when ok
    relaxation: str = "converged"  # the relaxation status of the policy's shape

    @property
    def message(self) -> str:
        """The reason when it failed, else the table's sentence."""
        return self.reason or results.message(self.status)


def verify_policy(structure: Structure, policy: Policy, tol: float = 1e-6,
                  gravity: ground.Gravity | None = None) -> PolicyCheck:  # fmt: skip
    """Relax `policy` with its failures and test that the base rests on the facet holding the
    rotation edge, h ≤ 0 and the landing polygon's kind; with `gravity`, the resting facet and h on
    the shape held on the base under its weight (`onboard.physics.ground`), the landing on the
    relaxed shape (as `ground.best_step`)."""
    result = relax(structure, np.array(policy.lengths), broken=sorted(policy.broken),
                   jammed=dict(policy.jammed), settings=RelaxSettings(tol=tol))  # fmt: skip
    held = result if gravity is None else ground.settle(structure, result, policy.base, gravity,
                                                        broken=sorted(policy.broken), tol=tol).equilibrium  # fmt: skip
    row = stability.step_table(structure).find(policy.base, *policy.axis)
    h = float(stability.heuristic(structure, held.positions, np.array([row]))[0, 0])
    landed = int(stability.landing(structure, result.positions, np.array([row])).face[0, 0])
    rest = float(stability.resting(structure, held.positions, np.array([row])).margin[0, 0])
    wanted = structure.step_type(policy.step_type).landing
    if held.status[0] != "converged":
        status, reason = "relaxation_failed", f"relaxation {held.status[0]}"
    elif rest < 0:
        status = "not_resting"
        reason = f"the base rests on its other facet ({-rest:.5f} m past the diagonal): the edge is not on the ground"
    elif h > 0:
        status, reason = "does_not_tip", f"h = {h:+.5f} m > 0: the robot does not tip"
    elif landed < 0 or structure.faces[landed].kind != wanted:
        kind = structure.faces[landed].kind if landed >= 0 else "no face"
        status, reason = "wrong_landing", f"lands on {kind}, not {wanted}"
    else:
        status, reason = "verified", ""
    return PolicyCheck(ok=results.code(status).ok, heuristic=h, landing=landed, status=status, reason=reason,
                       relaxation=held.status[0])  # fmt: skip


def robust_policy_h(structure: Structure, policy: Policy, error: ModelError | None = None,
                    images: bool = False) -> float:  # fmt: skip
    """m: the policy's robust h (`onboard.physics.robust`, default model errors) over its own step;
    with `images`, the worst over its images under every symmetry (each meets other draws)."""
    images = images and not (policy.broken or policy.jammed)  # failures map with the policy: its own image
    mapped = [policy.mapped(structure, element) for element in symmetry_group(structure)] if images else [policy]
    nominal = relax(structure, np.array([p.lengths for p in mapped]), broken=sorted(policy.broken),
                    jammed=dict(policy.jammed), settings=RelaxSettings(tol=1e-6, check_rigidity=False))  # fmt: skip
    table = stability.step_table(structure)
    rows = np.array([table.find(p.base, *p.axis) for p in mapped])
    choice = stability.StepChoice(rows, policy.step_type, structure.step_type(policy.step_type).landing)
    return float(robust_heuristic(structure, nominal, choice, error or ModelError(), broken=sorted(policy.broken),
                                  jammed=dict(policy.jammed)).robust.max())  # fmt: skip
