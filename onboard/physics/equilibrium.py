"""The relaxation's settings, result and input error: what `relax` takes and returns.

Kept apart from `relax` so that the loops in `relax_kernel` can build results without importing
the entry point (imports run one way: relax → relax_kernel → equilibrium). Units: m, N, J.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from tensegrity_roll.onboard.core import results
from tensegrity_roll.onboard.core.errors import TensegrityError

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
        if not (math.isfinite(self.tol) and self.tol > 0):
            raise RelaxInputError(f"tolerance must be a positive number of newtons, got {self.tol}")
        if self.max_iterations < 1:
            raise RelaxInputError(f"max_iterations must be at least 1, got {self.max_iterations}")
        if not self.mass_factor >= 0.5:
            raise RelaxInputError(f"mass_factor must be at least 0.5 for stability, got {self.mass_factor}")
        if not (math.isfinite(self.newton_switch) and self.newton_switch > 0):
            raise RelaxInputError(f"newton_switch must be a positive number of newtons, got {self.newton_switch}")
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
    # (B,) N/m: the smallest stiffness beyond rigid motion — exact for batches of up to 8 shapes of
    # structures with up to 64 rod coordinates (six- and twelve-rod) and for every mechanism;
    # otherwise a rigid shape reports the certified lower bound (1e-7 × the largest cable
    # stiffness, by a Cholesky test); 0 where not checked
    min_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # (B,) why a shape is `cap`: "stalled: …" (no progress; very soft or not an equilibrium) or
    # "iteration cap"; "" for every other status
    reason: list[str] = field(default_factory=list)

    @property
    def converged(self) -> np.ndarray:
        """(B,) bool: the shape is a verified, prestressed, rigid equilibrium."""
        return np.array([s == "converged" for s in self.status])

    @property
    def ok(self) -> np.ndarray:
        """(B,) bool: the shape can be used (`converged`; the result language of `onboard.core.results`)."""
        return self.converged

    @property
    def message(self) -> list[str]:
        """(B,) the sentence of each shape's status, with its reason when it has one."""
        reasons = self.reason or [""] * len(self.status)
        return [results.message(status, reason) for status, reason in zip(self.status, reasons, strict=True)]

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
            elif name in ("status", "reason") and len(value) == self.batch:
                fields[name] = list(np.array(value, dtype=object)[index])
            else:
                fields[name] = value
        return replace(self, **fields)
