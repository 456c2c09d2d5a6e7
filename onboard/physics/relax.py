"""Batched dynamic relaxation with kinetic damping (paper Eqs. 1-14), rods as exact constraints.

`relax(structure, lengths)` finds the free equilibrium shape (no gravity, no ground) for one or
many actuation vectors. The method, per shape:

1. Dynamic relaxation: leapfrog integration of fictitious node masses (Eqs. 3-5) under the cable
   forces (Eqs. 8-11, tension-only). Rods are held exactly: the rod-axial part of the node forces
   is removed (the constraint force of Eqs. 12-13), so velocities gain no relative axial part from
   them, and after each position update both rod ends are moved along the rod so that it has
   exactly its length (this also removes what rotation leaves and supplies the centripetal term
   of Eq. 13). Kinetic damping: when the kinetic energy
   (Eq. 6) falls, every velocity of that shape is set to zero and the next half step restarts
   with Eq. 5. The fictitious mass is chosen from the nodal stiffness so that a unit time step is
   stable (Gershgorin bound, `mass_factor` ≥ 0.5).
2. Newton polish (optional, default on): once the residual is below `newton_switch`, a
   constrained Newton iteration on the equilibrium equations with the rod lengths as Lagrange
   constraints takes the residual to `tol` in a few steps. A shape whose Newton step fails to
   reduce the residual goes back to relaxation. `polish=False` gives the plain method.
3. Checks: status ``slack`` when no cable carries tension (no prestress: the shape is not
   determined), ``mechanism`` when the tangent stiffness on the rod-constraint manifold has a
   zero or negative mode beyond rigid motion, ``diverged`` when the integration blew up (the last
   finite shape is returned, never a NaN), ``cap`` when the iteration cap was reached.

Arrays are shaped (batch, nodes, 3) for positions and (batch, cables) for lengths and tensions,
in the structure's node and cable order. Units: m, N, J. Imports numpy and the standard library.
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import mechanics
from tensegrity_roll.onboard.physics import relax_kernel as rk
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium, RelaxInputError, RelaxSettings


def actuation_matrix(structure: Structure, lengths: np.ndarray | None) -> np.ndarray:
    """(B, C) m from None (the neutral), (C,) or (B, C); RelaxInputError on a bad shape or value."""
    if lengths is None:
        return structure.d_neutral[None, :].astype(float)
    try:
        array = np.array(lengths, dtype=float)
    except (TypeError, ValueError):
        raise RelaxInputError("cable lengths must be numbers") from None
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != structure.n_cables:
        raise RelaxInputError(
            f"expected {structure.n_cables} cable lengths per shape, got array of shape {np.shape(lengths)}"
        )
    if not np.isfinite(array).all():
        raise RelaxInputError("cable lengths must be finite (found NaN or inf)")
    if (array < 0).any():
        raise RelaxInputError("cable lengths must not be negative")
    return array


def _start_positions(structure: Structure, start: np.ndarray | None, batch: int) -> np.ndarray:
    if start is None:
        return np.broadcast_to(structure.positions, (batch, structure.n_nodes, 3)).copy()
    array = np.array(start, dtype=float)
    if array.ndim == 2:
        array = np.broadcast_to(array, (batch, *array.shape)).copy()
    if array.shape != (batch, structure.n_nodes, 3):
        raise RelaxInputError(
            f"start positions must be ({structure.n_nodes}, 3) or ({batch}, {structure.n_nodes}, 3), "
            f"got {np.shape(start)}"
        )
    if not np.isfinite(array).all():
        raise RelaxInputError("start positions must be finite (found NaN or inf)")
    return array


def _cable_mask(structure: Structure, cables: object, what: str) -> np.ndarray:
    mask = np.zeros(structure.n_cables, dtype=bool)
    if cables is None:
        return mask
    for cable in cables:  # type: ignore[attr-defined]
        index = int(cable)
        if not 0 <= index < structure.n_cables:
            raise RelaxInputError(f"{what} cable index {index} is out of range 0..{structure.n_cables - 1}")
        mask[index] = True
    return mask


def relax(
    structure: Structure,
    lengths: np.ndarray | None = None,
    *,
    start: np.ndarray | None = None,
    broken: object = None,
    jammed: dict[int, float] | None = None,
    settings: RelaxSettings | None = None,
    external: np.ndarray | None = None,
) -> Equilibrium:
    """Equilibrium shapes of `structure` for actuation `lengths` ((C,) or (B, C) m).

    `start`: warm-start positions ((N, 3) or (B, N, 3) m); default the robot's start shape.
    `broken`: cable indices removed from the structure. `jammed`: {cable: d (m)} overriding the
    given lengths. `external`: forces on the nodes ((N, 3) or (B, N, 3) N), added to the cable
    forces — none by default (a free structure: loads need supports to balance them). Never
    returns NaN; see the module docstring for the statuses.
    """
    settings = (settings or RelaxSettings()).validated()
    actuation = actuation_matrix(structure, lengths).copy()
    for cable, value in (jammed or {}).items():
        if not 0 <= int(cable) < structure.n_cables:
            raise RelaxInputError(f"jammed cable index {cable} is out of range")
        if not np.isfinite(value) or value < 0:
            raise RelaxInputError(f"jammed length of cable {cable} must be a finite length, got {value}")
        actuation[:, int(cable)] = value
    broken_mask = _cable_mask(structure, broken, "broken")
    positions = _start_positions(structure, start, actuation.shape[0])
    contact = structure.rod_contact if settings.rod_contact is None else settings.rod_contact
    kernel = mechanics.kernel_for(structure, broken_mask, contact)
    if external is not None:
        external = np.array(external, dtype=float)
        if external.shape not in ((structure.n_nodes, 3), (actuation.shape[0], structure.n_nodes, 3)):
            raise RelaxInputError(f"external forces must be ({structure.n_nodes}, 3) or "
                                  f"({actuation.shape[0]}, {structure.n_nodes}, 3), got {external.shape}")  # fmt: skip
        if not np.all(np.isfinite(external)):
            raise RelaxInputError("external forces must be finite (found NaN or inf)")
    return rk.solve(kernel, actuation, positions, settings, external)
