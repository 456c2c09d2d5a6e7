"""Rod coordinates: the tangent space of the rod-length constraints, five unknowns per rod.

Rod r joins internal nodes 2r and 2r+1 and has unit axis e. It moves by a translation t (3) and a
rotation w (2) about two unit vectors U = (u1, u2) normal to e: its ends move by
δx_a = (t − U w)/√2 and δx_b = (t + U w)/√2. This map T from rod coordinates to node displacements
has orthonormal columns and spans every motion that keeps the rod lengths to first order, so
Tᵀ f is the out-of-balance force left after the best rod compressions (same 2-norm) and Tᵀ H T
has the eigenvalues of the stiffness H on the constraint manifold. Nodes on no rod keep their three
coordinates. A reduced vector is laid out [rod 0 (t, w), rod 1 (t, w), …, free nodes (3 each)]:
5R + 3F unknowns instead of the 3N + R of the constrained (KKT) form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_SQRT_HALF = float(np.sqrt(0.5))


def _normals(axes: np.ndarray) -> np.ndarray:
    """(B, R, 3, 2): two unit vectors normal to each unit rod axis (B, R, 3) and to each other."""
    helper = np.zeros_like(axes)
    np.put_along_axis(helper, np.argmin(np.abs(axes), axis=-1)[..., None], 1.0, axis=-1)
    first = np.cross(axes, helper)
    first /= np.linalg.norm(first, axis=-1, keepdims=True)
    return np.stack([first, np.cross(axes, first)], axis=-1)


@dataclass(frozen=True)
class RodFrame:
    """The rod-coordinate map T at a batch of shapes: the rods' normal vectors and the sizes."""

    normals: np.ndarray  # (B, R, 3, 2)
    n_free: int  # nodes on no rod

    @classmethod
    def at(cls, x: np.ndarray, n_rods: int) -> RodFrame:
        """The frame at shapes x (B, N, 3) m whose first 2R nodes are the rod ends."""
        axes = x[:, 1 : 2 * n_rods : 2] - x[:, 0 : 2 * n_rods : 2]
        axes = axes / np.linalg.norm(axes, axis=-1, keepdims=True)
        return cls(_normals(axes), x.shape[1] - 2 * n_rods)

    @property
    def size(self) -> int:
        """Unknowns per shape: 5R + 3F."""
        return 5 * self.normals.shape[1] + 3 * self.n_free

    def take(self, index: np.ndarray) -> RodFrame:
        return RodFrame(self.normals[index], self.n_free)

    def reduce(self, f: np.ndarray) -> np.ndarray:
        """Tᵀ f: node vectors (B, N, 3, *K) to reduced vectors (B, 5R + 3F, *K)."""
        batch, n_rods, extra = f.shape[0], self.normals.shape[1], f.shape[3:]
        first, second = f[:, 0 : 2 * n_rods : 2], f[:, 1 : 2 * n_rods : 2]
        rods = np.empty((batch, n_rods, 5, *extra))
        np.multiply(first + second, _SQRT_HALF, out=rods[:, :, :3])
        rods[:, :, 3:] = np.einsum("brkj,brk...->brj...", self.normals, second - first) * _SQRT_HALF
        rods = rods.reshape(batch, 5 * n_rods, *extra)
        if not self.n_free:
            return rods
        return np.concatenate([rods, f[:, 2 * n_rods :].reshape(batch, 3 * self.n_free, *extra)], axis=1)

    def expand(self, xi: np.ndarray) -> np.ndarray:
        """T ξ: reduced vectors (B, 5R + 3F) to node displacements (B, N, 3)."""
        batch, n_rods = xi.shape[0], self.normals.shape[1]
        rods = xi[:, : 5 * n_rods].reshape(batch, n_rods, 5)
        turn = np.einsum("brkj,brj->brk", self.normals, rods[:, :, 3:])
        out = np.empty((batch, 2 * n_rods + self.n_free, 3))
        np.multiply(rods[:, :, :3] - turn, _SQRT_HALF, out=out[:, 0 : 2 * n_rods : 2])
        np.multiply(rods[:, :, :3] + turn, _SQRT_HALF, out=out[:, 1 : 2 * n_rods : 2])
        out[:, 2 * n_rods :] = xi[:, 5 * n_rods :].reshape(batch, self.n_free, 3)
        return out

    def reduce_matrix(self, matrix: np.ndarray) -> np.ndarray:
        """Tᵀ M T for symmetric node matrices M (B, 3N, 3N): (B, 5R + 3F, 5R + 3F)."""
        batch, size = matrix.shape[0], matrix.shape[1]
        rows = self.reduce(matrix.reshape(batch, size // 3, 3, size))  # (B, m, 3N) = Tᵀ M
        return self.reduce(rows.transpose(0, 2, 1).reshape(batch, size // 3, 3, -1))  # Tᵀ (Tᵀ M)ᵀ
