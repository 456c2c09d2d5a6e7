"""Rod coordinates: the tangent space of the rod-length constraints, five unknowns per rod.

Rod r joins internal nodes 2r and 2r+1 and has unit axis e. It moves by a translation t (3) and a
rotation w (2) about two unit vectors U = (u1, u2) normal to e: its ends move by
δx_a = (t − U w)/√2 and δx_b = (t + U w)/√2. This map T from rod coordinates to node displacements
has orthonormal columns and spans every motion that keeps the rod lengths to first order, so
Tᵀ f is the out-of-balance force left after the best rod compressions (same 2-norm) and Tᵀ H T
has the eigenvalues of the stiffness H on the constraint manifold. Nodes on no rod are bodies of
their own with three coordinates, padded to five (the two padding coordinates belong to no motion;
`RodFrame.padding` lists them). A reduced vector is laid out [body 0 (5), body 1 (5), …], rods
first: 5 unknowns per rod instead of the 3N + R of the constrained (KKT) form.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.physics.mechanics import dot3

_SQRT_HALF = float(np.sqrt(0.5))


_CROSS_A, _CROSS_B = np.array([1, 2, 0, 2, 0, 1]), np.array([2, 0, 1, 1, 2, 0])  # a × b = a₁b₂ − a₂b₁, …
_EYE = np.eye(3)


def _cross(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """a × b over the last axis (3), by index takes (np.cross costs ten times more on small arrays):
    the six products in one go, then one difference."""
    products = a.take(_CROSS_A, axis=-1)
    products *= b.take(_CROSS_B, axis=-1)
    return np.subtract(products[..., :3], products[..., 3:], out=out)


def _normals(axes: np.ndarray, reference: np.ndarray | None, out: np.ndarray) -> np.ndarray:
    """`out` (B, R, 3, 2): two unit vectors normal to each unit rod axis (B, R, 3) and to each other.

    Without `reference` the first is normal to the coordinate axis least along the rod; with
    `reference` (B, R, 3, 2, the normals at a nearby shape) it is the reference's first normal made
    normal to the new axis, so that the rod coordinates turn with the rods instead of jumping."""
    if reference is None:  # axes × e_k, k the coordinate least along the rod
        first = _cross(axes, _EYE[np.argmin(np.abs(axes), axis=-1)])
    else:  # the part of the old normal across the new axis: n − (n·e) e
        old = reference[..., 0]
        first = old - dot3(old, axes)[..., None] * axes
    first /= np.sqrt(dot3(first, first))[..., None]
    out[..., 0] = first
    _cross(axes, first, out=out[..., 1])
    return out


@lru_cache(maxsize=64)
def _translation_maps(n_nodes: int, n_rods: int) -> np.ndarray:
    """(N, 3, 5): each node's share of its body's translation (√½ I on a rod, I for a free node), the
    rotation columns zero."""
    maps = np.zeros((n_nodes, 3, 5))
    maps[: 2 * n_rods, :, :3] = _SQRT_HALF * np.eye(3)
    maps[2 * n_rods :, :, :3] = np.eye(3)
    return maps


@lru_cache(maxsize=64)
def _indices(n_bodies: int, n_rods: int) -> tuple[np.ndarray, np.ndarray]:
    """(0 … 5 × bodies − 1, the free nodes' two unused coordinates): `RodFrame.diagonal`, `RodFrame.padding`."""
    free = 5 * np.arange(n_rods, n_bodies)
    return np.arange(5 * n_bodies), np.concatenate([free + 3, free + 4])


@lru_cache(maxsize=64)
def body_of_nodes(n_nodes: int, n_rods: int) -> np.ndarray:
    """(N,) the body of each internal node: rod r for nodes 2r, 2r+1, then one per free node."""
    return np.concatenate([np.arange(2 * n_rods) // 2, n_rods + np.arange(n_nodes - 2 * n_rods)])


@dataclass(frozen=True, eq=False)
class RodFrame:
    """The rod-coordinate map T at a batch of shapes, as one 3 × 5 map per node."""

    maps: np.ndarray  # (B, N, 3, 5): a node's displacement per coordinate of its body
    n_rods: int

    @classmethod
    def at(cls, x: np.ndarray, n_rods: int, reference: np.ndarray | None = None) -> RodFrame:
        """The frame at shapes x (B, N, 3) m whose first 2R nodes are the rod ends; `reference`:
        the `normals` of a frame at nearby shapes, whose rotation coordinates this one continues."""
        batch, n_nodes, two_r = x.shape[0], x.shape[1], 2 * n_rods
        maps = np.empty((batch, n_nodes, 3, 5))
        maps[:] = _translation_maps(n_nodes, n_rods)
        if n_rods:
            axes = x[:, 1:two_r:2] - x[:, 0:two_r:2]
            axes /= np.sqrt(dot3(axes, axes))[..., None]
            turn = _normals(axes, reference, maps[:, 1:two_r:2, :, 3:])
            turn *= _SQRT_HALF
            np.negative(turn, out=maps[:, 0:two_r:2, :, 3:])
        return cls(maps, n_rods)

    @property
    def normals(self) -> np.ndarray:
        """(B, R, 3, 2): each rod's two rotation directions (scaled by 1/√2; `at` takes them as a reference)."""
        return self.maps[:, 1 : 2 * self.n_rods : 2, :, 3:]

    @property
    def n_bodies(self) -> int:
        return self.maps.shape[1] - self.n_rods

    @property
    def size(self) -> int:
        """Unknowns per shape: 5 per body."""
        return 5 * self.n_bodies

    @property
    def diagonal(self) -> np.ndarray:
        """Indices 0 … size − 1 (for the diagonal of a reduced matrix)."""
        return _indices(self.n_bodies, self.n_rods)[0]

    @property
    def padding(self) -> np.ndarray:
        """Indices of the two unused coordinates of every free node's body."""
        return _indices(self.n_bodies, self.n_rods)[1]

    def reduce(self, f: np.ndarray) -> np.ndarray:
        """Tᵀ f: node vectors (B, N, 3, *K) to reduced vectors (B, 5 × bodies, *K).

        Per rod, (f_a + f_b)/√2 and the scaled normals' components of f_b − f_a: sums and
        differences of whole arrays, not one small product per node."""
        batch, n_nodes, two_r, extra = f.shape[0], f.shape[1], 2 * self.n_rods, f.shape[3:]
        flat = f.reshape(batch, n_nodes, 3, -1)
        first, second = flat[:, 0:two_r:2], flat[:, 1:two_r:2]
        out = np.empty((batch, self.n_bodies, 5, flat.shape[3]))
        np.add(first, second, out=out[:, : self.n_rods, :3])
        out[:, : self.n_rods, :3] *= _SQRT_HALF
        np.matmul(self.maps[:, 1:two_r:2, :, 3:].transpose(0, 1, 3, 2), second - first, out=out[:, : self.n_rods, 3:])
        if n_nodes > two_r:
            out[:, self.n_rods :, :3] = flat[:, two_r:]
            out[:, self.n_rods :, 3:] = 0.0
        return out.reshape(batch, self.size, *extra)

    def expand(self, xi: np.ndarray) -> np.ndarray:
        """T ξ: reduced vectors (B, 5 × bodies) to node displacements (B, N, 3)."""
        bodies = xi.reshape(xi.shape[0], self.n_bodies, 5)
        per_node = bodies.take(body_of_nodes(self.maps.shape[1], self.n_rods), axis=1)
        return np.matmul(self.maps, per_node[..., None])[..., 0]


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
