"""Symmetric positive definite systems solved many times with one factorisation, numpy only.

numpy factorises (`np.linalg.cholesky`) but has no triangular solve: `np.linalg.solve` on the
factor is a full LU again, O(m³) per right-hand side. `Factors` keeps, for a batch of matrices,
the factors L (M = L Lᵀ) and the inverses of their diagonal blocks of `BLOCK` rows, so that a
solve is a blocked forward and back substitution — two matrix-vector products per block, O(m²) —
and the factorisation is paid once for many solves (chord Newton). The block inverses come from
`lower_inverse`, a few batched products: LAPACK's inverse of many small matrices is slower than
the Cholesky factorisation itself.
"""

from __future__ import annotations

import contextlib
from functools import lru_cache

import numpy as np

BLOCK = 64  # rows per diagonal block (a power of two): fewer blocks cost fewer numpy calls per solve
_Index = slice | tuple[slice, slice]  # rows of one right-hand side (m[, r]) or of a stack of them (K, m, r)


@lru_cache(maxsize=16)
def _lower_left(size: int, half: int) -> np.ndarray:
    """Flat indices into a (size × size) matrix of the lower-left (half × half) quarter of each
    diagonal block of 2·half rows: shape (size / 2·half, half, half)."""
    start = 2 * half * np.arange(size // (2 * half))
    rows = start[:, None, None] + half + np.arange(half)[None, :, None]
    cols = start[:, None, None] + np.arange(half)[None, None, :]
    return (rows * size + cols).astype(np.intp)


def lower_inverse(lower: np.ndarray) -> np.ndarray:
    """Inverses (K, b, b) of lower triangular matrices (K, b, b), b a power of two, with nonzero
    diagonals: by doubling, the inverse of [[A, 0], [C, D]] being [[A⁻¹, 0], [−D⁻¹ C A⁻¹, D⁻¹]]."""
    count, size = lower.shape[0], lower.shape[1]
    flat = lower.reshape(count, size * size)
    inverse = (1.0 / flat[:, :: size + 1]).reshape(count, size, 1, 1)  # the 1 × 1 blocks
    half = 1
    while half < size:
        pairs = inverse.reshape(count, size // (2 * half), 2, half, half)
        first, second = pairs[:, :, 0], pairs[:, :, 1]
        joined = np.zeros((count, size // (2 * half), 2 * half, 2 * half))
        joined[:, :, :half, :half] = first
        joined[:, :, half:, half:] = second
        corner = flat[:, _lower_left(size, half)]
        np.negative(np.matmul(second, np.matmul(corner, first)), out=joined[:, :, half:, :half])
        inverse, half = joined, 2 * half
    return inverse.reshape(count, size, size)


def cholesky(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower factors (B, m, m) of symmetric matrices (B, m, m) and a (B,) bool of those that are
    positive definite; a matrix that is not gets the identity as its (unusable) factor."""
    try:
        return np.linalg.cholesky(matrix), np.ones(matrix.shape[0], dtype=bool)
    except np.linalg.LinAlgError:
        lower = np.broadcast_to(np.eye(matrix.shape[1]), matrix.shape).copy()
        ok = np.zeros(matrix.shape[0], dtype=bool)
        for b in range(matrix.shape[0]):
            with contextlib.suppress(np.linalg.LinAlgError):
                lower[b] = np.linalg.cholesky(matrix[b])
                ok[b] = True
        return lower, ok


class Factors:
    """Cholesky factors of up to `batch` SPD matrices of size m, stored by row and replaced rows at
    a time (`store`); `solve` works on any subset of rows.

    Kept per diagonal block k of `width` rows: its row panel left of the diagonal, L[k, :k]
    (contiguous, the only part of L the solves read), and the inverse of its diagonal block. The
    forward solve reads the panels row by row; the backward solve reads the same panels transposed,
    subtracting each solved block from the rows above it (no column panels, no copy of L kept). A
    batch of one keeps views of its factor instead (strided rows, as BLAS reads them), and one
    shape is solved with 2-d products (`_substitute`)."""

    def __init__(self, batch: int, size: int) -> None:
        self.width = min(BLOCK, 1 << max(0, size - 1).bit_length())  # a power of two, at most BLOCK
        self.blocks = [slice(a, min(a + self.width, size)) for a in range(0, size, self.width)]
        # `_substitute`'s indices: each block's rows and the rows above it, of one shape and of a stack
        self.keys = [(b, slice(b.start) if b.start else None) for b in self.blocks]
        self.stack_keys = [((slice(None), b), (slice(None), slice(b.start)) if b.start else None) for b in self.blocks]
        filled = batch if batch > 1 else 0  # a batch of one is only ever stored whole (views, `store`)
        self.panels = [np.zeros((filled, b.stop - b.start, b.start)) for b in self.blocks]
        self.inverses = np.zeros((filled, len(self.blocks), self.width, self.width))
        self.one: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])  # a batch of one: `_views(0)` once stored
        self.batch = batch

    def store(self, rows: np.ndarray, matrix: np.ndarray) -> np.ndarray:
        """Factorise matrix (K, m, m) into `rows` (K,); returns a (K,) bool of the positive
        definite ones (the others' rows hold nothing usable)."""
        lower, ok = cholesky(matrix)
        if not rows.size:
            return ok
        diagonal = np.zeros((rows.size, len(self.blocks), self.width, self.width))
        for k, block in enumerate(self.blocks):
            diagonal[:, k, : block.stop - block.start, : block.stop - block.start] = lower[:, block, block]
        last = self.blocks[-1].stop - self.blocks[-1].start
        diagonal[:, -1, np.arange(last, self.width), np.arange(last, self.width)] = 1.0  # padding: identity
        inverses = lower_inverse(diagonal.reshape(-1, self.width, self.width)).reshape(diagonal.shape)
        if self.batch == 1:  # one shape: views of its factor, no copies, and their 2-d views for `solve`
            self.panels = [lower[:, block, : block.start] for block in self.blocks]
            self.inverses = inverses
            self.one = self._views(0)
        elif _whole(rows, self.batch):
            self.panels = [np.ascontiguousarray(lower[:, block, : block.start]) for block in self.blocks]
            self.inverses = inverses
        else:
            for k, block in enumerate(self.blocks):
                self.panels[k][rows] = lower[:, block, : block.start]
            self.inverses[rows] = inverses
        return ok

    def solve(self, rows: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """(K, m[, r]): M⁻¹ rhs for the stored matrices `rows` (K,) and right-hand sides rhs (K, m), or
        r of them per matrix (K, m, r)."""
        if rows.size == 1:  # one shape: 2-d products on 2-d views of its factor
            panels, inverses = self.one if self.batch == 1 else self._views(int(rows[0]))
            return _substitute(self.keys, panels, inverses, rhs[0])[None]
        whole = _whole(rows, self.batch)
        panels = self.panels if whole else [p[rows] for p in self.panels]
        stored = self.inverses if whole else self.inverses[rows]
        inverses = [stored[:, k, : b.stop - b.start, : b.stop - b.start] for k, b in enumerate(self.blocks)]
        if rhs.ndim == 2:  # one right-hand side per matrix: a column each
            return _substitute(self.stack_keys, panels, inverses, rhs[..., None])[..., 0]
        return _substitute(self.stack_keys, panels, inverses, rhs)

    def _views(self, row: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """2-d views of the stored `row`'s panels (w_k, a_k) and inverted diagonal blocks (w_k, w_k)."""
        sizes = [block.stop - block.start for block in self.blocks]
        return [panel[row] for panel in self.panels], [self.inverses[row, k, :w, :w] for k, w in enumerate(sizes)]


def _substitute(keys: list[tuple[_Index, _Index | None]], panels: list[np.ndarray], inverses: list[np.ndarray],
                rhs: np.ndarray) -> np.ndarray:  # fmt: skip
    """M⁻¹ rhs = L⁻ᵀ L⁻¹ rhs by blocks of rows, from block k's panel L[k, :k] and the inverse of its
    diagonal block: for one factor (panels (w_k, a_k), inverses (w_k, w_k), rhs (m[, r])) or a stack
    of K (panels (K, w_k, a_k), inverses (K, w_k, w_k), rhs (K, m, r)). `keys[k]` index rhs at block
    k's rows and at the rows above them (None for the first block): `Factors.keys` or `stack_keys`."""
    y = np.empty_like(rhs)
    for k, (rows, above) in enumerate(keys):  # L y = rhs, block row by block row
        part = rhs[rows]
        if above is not None:
            part = part - panels[k] @ y[above]
        y[rows] = inverses[k] @ part
    for k in range(len(keys) - 1, -1, -1):  # Lᵀ out = y: solve a block, take it out of the rows above
        rows, above = keys[k]
        y[rows] = inverses[k].swapaxes(-1, -2) @ y[rows]
        if above is not None:
            y[above] -= panels[k].swapaxes(-1, -2) @ y[rows]
    return y


def _whole(rows: np.ndarray, batch: int) -> bool:
    """`rows` are all rows 0 … batch − 1 in order."""
    return rows.size == batch and bool(np.all(rows == np.arange(batch)))
