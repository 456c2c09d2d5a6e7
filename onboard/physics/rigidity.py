"""Is an equilibrium rigid? The smallest stiffness of the structure beyond rigid motion.

On the rod-constraint manifold the Hessian of the Lagrangian (tangent stiffness with the rods'
geometric term, `onboard.physics.newton.lagrangian_hessian`) must be positive definite apart from
the six rigid motions. A mode with (nearly) zero or negative stiffness means the shape is not
determined by the actuation: a mechanism, e.g. after a cable breaks. The matrix is taken in rod
coordinates (`rod_coordinates`, 5 unknowns per rod, orthonormal, so its eigenvalues are the
stiffnesses); the test is a Cholesky factorisation, eigenvalues only where asked.
"""

from __future__ import annotations

import contextlib

import numpy as np
from tensegrity_roll.onboard.physics.mechanics import Kernel
from tensegrity_roll.onboard.physics.newton import stiffness_hessian
from tensegrity_roll.onboard.physics.rod_coordinates import RodFrame, reduced_rigid_basis

MECHANISM_FRACTION = 1e-7  # a mode softer than this fraction of the largest cable stiffness


def stiffness_matrix(kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """(B, m, m) N/m: Tᵀ H T + α G Gᵀ in rod coordinates (`rod_coordinates`), G the rigid motions.

    Rigid motions are null vectors of Tᵀ H T at an equilibrium, so adding α G Gᵀ (α = 1e3 × the
    largest cable stiffness) lifts exactly them; the other eigenvalues are the stiffnesses beyond
    rigid motion. `lam` (B, R) is the rod compression divided by the rod length (N/m)."""
    frame = RodFrame.at(x, kernel.n_rods)
    alpha = 1e3 * float(kernel.keff.max())
    matrix = stiffness_hessian(kernel, frame, x, slack_length, lam)
    rigid = reduced_rigid_basis(frame, x, kernel.rod_lengths)
    matrix += np.matmul(alpha * rigid, rigid.transpose(0, 2, 1))
    if frame.n_bodies > kernel.n_rods:
        matrix[:, frame.padding, frame.padding] += alpha  # free nodes' unused coordinates
    return matrix


def smallest_stiffness(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """(B,) N/m: the smallest eigenvalue of the stiffness on the constraint manifold, rigid motions
    excluded. `lam` (B, R) is the rod compression divided by the rod length."""
    return np.linalg.eigvalsh(stiffness_matrix(kernel, x, slack_length, lam))[:, 0]


def positive_definite(matrix: np.ndarray) -> np.ndarray:
    """(B,) bool: which symmetric matrices (B, m, m) have a Cholesky factorisation."""
    try:
        np.linalg.cholesky(matrix)
        return np.ones(matrix.shape[0], dtype=bool)
    except np.linalg.LinAlgError:
        out = np.zeros(matrix.shape[0], dtype=bool)
        for b in range(matrix.shape[0]):
            with contextlib.suppress(np.linalg.LinAlgError):
                np.linalg.cholesky(matrix[b])
                out[b] = True
        return out
