"""Is an equilibrium rigid? The smallest stiffness of the structure beyond rigid motion.

On the rod-constraint manifold the Hessian of the Lagrangian (tangent stiffness with the rods'
geometric term, `onboard.newton.lagrangian_hessian`) must be positive definite apart from the six
rigid motions. A mode with (nearly) zero or negative stiffness means the shape is not determined
by the actuation: a mechanism, e.g. after a cable breaks.
"""

from __future__ import annotations

import numpy as np

from onboard.mechanics import Kernel
from onboard.newton import constraint_jacobian, lagrangian_hessian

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


def smallest_stiffness(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """(B,) N/m: the smallest eigenvalue of the stiffness on the constraint manifold, rigid motions
    excluded. `lam` (B, R) is the rod compression divided by the rod length."""
    hessian = lagrangian_hessian(kernel, x, slack_length, lam)
    jac = constraint_jacobian(kernel, x)
    _, _, vt = np.linalg.svd(jac, full_matrices=True)
    tangent = vt[:, kernel.n_rods :]  # (B, 3N - R, 3N), rows span the constraint null space
    reduced = tangent @ hessian @ tangent.transpose(0, 2, 1)
    # Rigid motions are exact null vectors of the reduced stiffness at an equilibrium, so a
    # penalty on their span lifts them without touching any other eigenvalue.
    rigid = tangent @ rigid_motion_basis(x)
    penalty = 1e3 * float(kernel.keff.max()) * (rigid @ rigid.transpose(0, 2, 1))
    return np.linalg.eigvalsh(reduced + penalty)[:, 0]
