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

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from onboard import mechanics
from onboard import relax_kernel as rk
from onboard.errors import TensegrityError
from onboard.structure import Structure

Status = Literal["converged", "cap", "slack", "mechanism", "diverged"]


class RelaxInputError(TensegrityError):
    """The inputs of a relaxation are malformed (shape, NaN, unknown cable, bad setting)."""


@dataclass(frozen=True)
class RelaxSettings:
    """Solver settings. Forces in N, lengths in m."""

    tol: float = 1e-6  # converged when every node's out-of-balance force is at most this
    max_iterations: int = 20_000  # relaxation steps per shape, Newton steps counted too
    mass_factor: float = 0.8  # fictitious mass / nodal stiffness (unit time step); ≥ 0.5
    polish: bool = True  # Newton polish after relaxation
    newton_switch: float = 1.0  # N: residual below which Newton takes over
    newton_steps: int = 12  # Newton iterations at most per attempt
    dtype: str = "float64"  # "float32" runs the relaxation in single precision
    rod_contact: bool | None = None  # None: the robot file's default
    contact_stiffness: float = 2e4  # N/m, penalty for rod-rod overlap
    check_rigidity: bool = True  # compute the mechanism status
    stall_iterations: int = 3000  # stop a shape whose residual has not improved for this long

    def validated(self) -> RelaxSettings:
        """Self, or RelaxInputError naming the first bad setting."""
        if not (np.isfinite(self.tol) and self.tol > 0):
            raise RelaxInputError(f"tolerance must be a positive number of newtons, got {self.tol}")
        if self.max_iterations < 1:
            raise RelaxInputError(f"max_iterations must be at least 1, got {self.max_iterations}")
        if not self.mass_factor >= 0.5:
            raise RelaxInputError(f"mass_factor must be at least 0.5 for stability, got {self.mass_factor}")
        if self.dtype not in ("float32", "float64"):
            raise RelaxInputError(f"dtype must be float32 or float64, got {self.dtype!r}")
        return self


@dataclass
class Equilibrium:
    """Result of a batched relaxation. B shapes, N nodes, C cables, R rods."""

    positions: np.ndarray  # (B, N, 3) m
    cable_lengths: np.ndarray  # (B, C) m, node-to-node length of each edge
    actuation: np.ndarray  # (B, C) m, the d used (broken cables keep theirs)
    tensions: np.ndarray  # (B, C) N, zero when slack or broken
    spring_stretch: np.ndarray  # (B, C) m, stretch of one spring, (L - d)/n - l0 (may be < 0)
    rod_compression: np.ndarray  # (B, R) N, positive in compression
    residual: np.ndarray  # (B,) N, largest out-of-balance node force
    rod_length_error: np.ndarray  # (B,) m, largest |rod length - its length|
    iterations: np.ndarray  # (B,) relaxation steps plus Newton steps
    ke_resets: np.ndarray  # (B,) kinetic-energy peaks (velocity resets)
    energy: np.ndarray  # (B,) J, potential energy of the springs (Eq. 15)
    status: list[str]  # (B,) converged | cap | slack | mechanism | diverged
    # (B,) N/m: the smallest stiffness beyond rigid motion — exact for batches of up to 8 shapes and
    # for every mechanism; for larger batches a rigid shape reports the certified lower bound
    # (1e-7 × the largest cable stiffness); 0 where not checked
    min_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def converged(self) -> np.ndarray:
        """(B,) bool: the shape is a verified, prestressed, rigid equilibrium."""
        return np.array([s == "converged" for s in self.status])

    @property
    def batch(self) -> int:
        return int(self.positions.shape[0])

    def centre_of_mass(self, masses: np.ndarray) -> np.ndarray:
        """(B, 3) m: centre of mass for node masses (N,) kg."""
        return np.einsum("n,bnk->bk", masses / masses.sum(), self.positions)

    def take(self, index: np.ndarray | list[int] | slice) -> Equilibrium:
        """The sub-batch at `index`."""
        fields = {}
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == self.batch:
                fields[name] = value[index]
            elif name == "status":
                fields[name] = list(np.array(value, dtype=object)[index])
            else:
                fields[name] = value
        return replace(self, **fields)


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
    if not np.all(np.isfinite(array)):
        raise RelaxInputError("cable lengths must be finite (found NaN or inf)")
    if np.any(array < 0):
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
    if not np.all(np.isfinite(array)):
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
) -> Equilibrium:
    """Equilibrium shapes of `structure` for actuation `lengths` ((C,) or (B, C) m).

    `start`: warm-start positions ((N, 3) or (B, N, 3) m); default the robot's start shape.
    `broken`: cable indices removed from the structure. `jammed`: {cable: d (m)} overriding the
    given lengths. Never returns NaN; see the module docstring for the statuses.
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
    return rk.solve(kernel, actuation, positions, settings)
