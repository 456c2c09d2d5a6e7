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
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.physics.mechanics import Kernel
from tensegrity_roll.onboard.physics.newton import reduced_hessian
from tensegrity_roll.onboard.physics.rod_coordinates import RodFrame

_SQRT_HALF = float(np.sqrt(0.5))
MECHANISM_FRACTION = 1e-7  # a mode softer than this fraction of the largest cable stiffness


# e_k × q for k = x, y, z, as (row, column, component of q, sign) in a body's 5 × 6 block
_CROSS_ROW, _CROSS_COL = np.array([1, 2, 0, 2, 0, 1]), np.array([3, 3, 4, 4, 5, 5])
_CROSS_TAKE, _CROSS_SIGN = np.array([2, 1, 2, 0, 1, 0]), np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0])


@lru_cache(maxsize=64)
def _translations(n_bodies: int, n_rods: int, n_nodes: int) -> np.ndarray:
    """(bodies, 5, 6): the three unit translations in rod coordinates (√2 per rod body, 1 per free
    node, over √N), the rotation columns zero."""
    block = np.zeros((n_bodies, 5, 6))
    for k in range(3):
        block[:n_rods, k, k] = np.sqrt(2.0)
        block[n_rods:, k, k] = 1.0
    return block / np.sqrt(n_nodes)


def reduced_rigid_basis(frame: RodFrame, x: np.ndarray, rod_lengths: np.ndarray) -> np.ndarray:
    """(B, m, 6): the infinitesimal rigid motions of shapes x (B, N, 3) m with exact rods, in rod
    coordinates (`frame`): 3 translations and 3 rotations about the centroid, each of unit norm (T
    is orthonormal and rigid motions keep the rod lengths, so that is the node motion's norm).
    Independent, not orthogonal among the rotations. Built per body, not reduced from node
    vectors: a rod's translation coordinates are those of its midpoint × √2, and a rotation ω
    turns it by ω · (r × u) along each of its two scaled normals u (r its end difference, length
    `rod_lengths` (R,) m)."""
    batch, n_rods, two_r = x.shape[0], frame.n_rods, 2 * frame.n_rods
    c = x - x.mean(axis=1, keepdims=True)
    spread = np.einsum("bnk,bnk->bk", c, c)  # Σ over the nodes of c_k²
    basis = np.repeat(_translations(frame.n_bodies, n_rods, x.shape[1])[None], batch, axis=0)
    centre = np.empty((batch, frame.n_bodies, 3))
    np.add(c[:, 0:two_r:2], c[:, 1:two_r:2], out=centre[:, :n_rods])
    centre[:, :n_rods] *= _SQRT_HALF
    centre[:, n_rods:] = c[:, two_r:]
    basis[..., _CROSS_ROW, _CROSS_COL] = centre[..., _CROSS_TAKE] * _CROSS_SIGN  # e_k × centre, k = x, y, z
    if n_rods:  # r × u1 = |r| u2 and r × u2 = −|r| u1 for the frame's normals u1, u2 (scaled by √½)
        normals = frame.maps[:, 1:two_r:2, :, 3:]
        np.multiply(normals[..., ::-1], rod_lengths[:, None, None] * np.array([1.0, -1.0]),
                    out=basis[:, :n_rods, 3:, 3:].transpose(0, 1, 3, 2))  # fmt: skip
    basis[..., 3:] /= np.sqrt(spread.sum(axis=1, keepdims=True) - spread)[:, None, None, :]  # Σ |e_k × c|²
    return basis.reshape(batch, frame.size, 6)


def stiffness_matrix(kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """(B, m, m) N/m: Tᵀ H T + α G Gᵀ in rod coordinates (`rod_coordinates`), G the rigid motions.

    Rigid motions are null vectors of Tᵀ H T at an equilibrium, so adding α G Gᵀ (α = 1e3 × the
    largest cable stiffness) lifts exactly them; the other eigenvalues are the stiffnesses beyond
    rigid motion. `lam` (B, R) is the rod compression divided by the rod length (N/m)."""
    frame = RodFrame.at(x, kernel.n_rods)
    alpha = 1e3 * float(kernel.keff.max())
    matrix = reduced_hessian(kernel, frame, x, slack_length, lam)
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
