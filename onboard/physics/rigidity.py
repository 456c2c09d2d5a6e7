"""Is an equilibrium rigid? The smallest stiffness of the structure beyond rigid motion.

On the rod-constraint manifold the Hessian of the Lagrangian (tangent stiffness with the rods'
geometric term, `onboard.newton.lagrangian_hessian`) must be positive definite apart from the six
rigid motions. A mode with (nearly) zero or negative stiffness means the shape is not determined
by the actuation: a mechanism, e.g. after a cable breaks.
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.physics.mechanics import Kernel
from tensegrity_roll.onboard.physics.newton import constraint_jacobian, lagrangian_hessian

MECHANISM_FRACTION = 1e-7  # a mode softer than this fraction of the largest cable stiffness


def rigid_motion_basis(x: np.ndarray) -> np.ndarray:
    """(B, 3N, 6): unit-norm infinitesimal rigid motions (3 translations, 3 rotations about the
    centroid) of the shapes x (B, N, 3). Independent, not orthogonal among the rotations."""
    batch, n = x.shape[0], x.shape[1]
    c = x - x.mean(axis=1, keepdims=True)
    basis = np.zeros((batch, n, 3, 6))
    for k in range(3):
        basis[:, :, k, k] = 1.0
    basis[:, :, 1, 3], basis[:, :, 2, 3] = -c[..., 2], c[..., 1]  # about x
    basis[:, :, 0, 4], basis[:, :, 2, 4] = c[..., 2], -c[..., 0]  # about y
    basis[:, :, 0, 5], basis[:, :, 1, 5] = -c[..., 1], c[..., 0]  # about z
    basis = basis.reshape(batch, 3 * n, 6)
    return basis / np.linalg.norm(basis, axis=1, keepdims=True)


def _stiffness_matrix(kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """(B, 3N, 3N): P H P + α (I − P) + α G Gᵀ, with P the projector onto the rod-constraint
    tangent space and G the rigid motions. The three terms have orthogonal ranges (rods are
    disjoint, so the constraint rows are orthogonal; rigid motions are null vectors of P H P at an
    equilibrium), so its eigenvalues are those of the stiffness beyond rigid motion, plus ones of
    order α."""
    hessian = lagrangian_hessian(kernel, x, slack_length, lam)
    jac = constraint_jacobian(kernel, x)
    rows = jac / np.linalg.norm(jac, axis=2, keepdims=True)
    normal = rows.transpose(0, 2, 1) @ rows
    projector = np.eye(normal.shape[1]) - normal
    rigid = rigid_motion_basis(x)
    alpha = 1e3 * float(kernel.keff.max())
    return projector @ hessian @ projector + alpha * (normal + rigid @ rigid.transpose(0, 2, 1))


def smallest_stiffness(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """(B,) N/m: the smallest eigenvalue of the stiffness on the constraint manifold, rigid motions
    excluded. `lam` (B, R) is the rod compression divided by the rod length."""
    return np.linalg.eigvalsh(_stiffness_matrix(kernel, x, slack_length, lam))[:, 0]


def stiffer_than(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray, floor: float
) -> np.ndarray:
    """(B,) bool: every stiffness beyond rigid motion exceeds `floor` N/m (a Cholesky test, much
    cheaper than eigenvalues for large batches)."""
    matrix = _stiffness_matrix(kernel, x, slack_length, lam) - floor * np.eye(3 * kernel.n_nodes)
    try:
        np.linalg.cholesky(matrix)
        return np.ones(x.shape[0], dtype=bool)
    except np.linalg.LinAlgError:
        return np.linalg.eigvalsh(matrix)[:, 0] > 0
