"""Newton polish of nearly relaxed shapes in rod coordinates, and the tangent matrices it needs.

The rod lengths are constraints g(x) = ½(|x_b − x_a|² − L²) = 0 with multipliers λ (N/m, rod
compression divided by rod length). The Hessian of the Lagrangian H = K_T − Σ λ_r ∇²g_r, taken
at the least-squares λ of the current forces and restricted to the constraints' tangent space
(`rod_coordinates`: 5 unknowns per rod), is the Newton matrix — a Riemannian Newton method whose
iterates stay on exact rod lengths by projection. Against the constrained (KKT) form in 3N + R
unknowns this is a symmetric system in 5R, a third fewer unknowns and no multipliers; a tiny εI
keeps it regular along rigid motions (which the equations do not fix). Large structures reuse one
Cholesky factorisation over several steps (chord Newton, `_polish`), updated for cables that went
taut or slack meanwhile.
"""

from __future__ import annotations

import contextlib
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.physics.cholesky import Factors
from tensegrity_roll.onboard.physics.mechanics import (
    TINY,
    Evaluation,
    Kernel,
    cable_state,
    chunks,
    dot,
    evaluate,
    project_rods,
)
from tensegrity_roll.onboard.physics.rod_coordinates import RodFrame, body_of_nodes, reduced_rigid_basis

_SQRT_HALF = float(np.sqrt(0.5))


def _block_index(rows: np.ndarray, cols: np.ndarray, n: int) -> np.ndarray:
    """Flat indices in a (3n × 3n) matrix of the 3 × 3 blocks (rows[k], cols[k]): shape (K, 9)."""
    i, j = np.divmod(np.arange(9), 3)
    return ((3 * rows[:, None] + i) * 3 * n + 3 * cols[:, None] + j).astype(np.intp)


@lru_cache(maxsize=64)
def _assembly(kernel: Kernel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Flat block indices for the Hessian: cable off-diagonal pairs (both orders), node diagonals,
    rod-end diagonals (both ends), rod off-diagonals (both orders)."""
    n, nodes = kernel.n_nodes, np.arange(kernel.n_nodes)
    a, b = np.arange(0, 2 * kernel.n_rods, 2), np.arange(1, 2 * kernel.n_rods, 2)
    off = np.concatenate([_block_index(kernel.ci, kernel.cj, n), _block_index(kernel.cj, kernel.ci, n)])
    rod_diagonal = np.concatenate([_block_index(a, a, n), _block_index(b, b, n)])
    rod_off = np.concatenate([_block_index(a, b, n), _block_index(b, a, n)])
    return off, _block_index(nodes, nodes, n), rod_diagonal, rod_off


def lagrangian_hessian(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """(B, 3N, 3N) N/m: K_T − Σ λ_r ∇²g_r, the tangent stiffness with the rods' geometric term — the
    full-coordinate reference the tests check the reduced assemblies (`reduced_hessian`) against.

    Assembled by flat block indices straight into the final layout (no 5-d temporaries)."""
    batch, n = x.shape[0], kernel.n_nodes
    state = cable_state(kernel, x, slack_length)
    unit = state.vectors / state.lengths[..., None]
    outer = unit[..., :, None] * unit[..., None, :]
    taut = (state.tensions > 0).astype(x.dtype)
    block = ((kernel.keff * taut - state.density)[..., None, None] * outer
             + state.density[..., None, None] * np.eye(3)).reshape(batch, -1, 9)  # fmt: skip
    off, diagonal, rod_diagonal, rod_off = _assembly(kernel)
    flat = np.zeros((batch, 9 * n * n))
    flat[:, off.ravel()] = -np.concatenate([block, block], axis=1).reshape(batch, -1)
    flat[:, diagonal.ravel()] = (kernel.abs_incidence.T @ block).reshape(batch, -1)
    identity = (lam[..., None] * np.eye(3).ravel()).reshape(batch, -1)
    flat[:, rod_diagonal.ravel()] -= np.concatenate([identity, identity], axis=1)
    flat[:, rod_off.ravel()] = np.concatenate([identity, identity], axis=1)
    return flat.reshape(batch, 3 * n, 3 * n)


_BLOCK_ROW, _BLOCK_COL = np.divmod(np.arange(25), 5)  # row and column of each entry of a flat 5 × 5 block


@lru_cache(maxsize=64)
def _reduced_assembly(kernel: Kernel) -> np.ndarray:
    """Flat indices into a (m × m) rod-coordinate matrix (m = 5 × bodies) of the values that
    `_cable_block_hessian` sums: the 5 × 5 blocks per cable (i, i), (j, j), (i, j), (j, i) of its end
    bodies, then per node (n, n) of its body ((4C + N) × 25), then the two rotation coordinates of
    every rod on the diagonal (2R)."""
    body = body_of_nodes(kernel.n_nodes, kernel.n_rods)
    size = 5 * (kernel.n_rods + kernel.n_nodes - 2 * kernel.n_rods)
    first, second = body[kernel.ci], body[kernel.cj]
    rows = np.concatenate([first, second, first, second, body])
    cols = np.concatenate([first, second, second, first, body])
    blocks = (5 * rows[:, None] + _BLOCK_ROW) * size + 5 * cols[:, None] + _BLOCK_COL
    turn = 5 * np.arange(kernel.n_rods)[:, None] + np.array([3, 4])
    return np.concatenate([blocks.ravel(), (turn * (size + 1)).ravel()]).astype(np.intp)


_BODY_BLOCK_SIZE = 96  # up to this many node coordinates (3N), Tᵀ H T is summed per body pair (six- and twelve-rod)


def reduced_hessian(
    kernel: Kernel, frame: RodFrame, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """(B, m, m) N/m: Tᵀ H T, the Hessian of the Lagrangian in rod coordinates (`frame`), for Newton
    and the rigidity check.

    Small structures (six- and twelve-rod) sum it per body pair (`_body_block_hessian`), larger
    ones assemble the cables' 5 × 5 blocks (`_cable_block_hessian`); neither forms the 3N × 3N H."""
    if 3 * kernel.n_nodes > _BODY_BLOCK_SIZE:
        return _cable_block_hessian(kernel, frame, x, slack_length, lam)
    return _body_block_hessian(kernel, frame, x, slack_length, lam)


@lru_cache(maxsize=64)
def _body_assembly(kernel: Kernel) -> tuple[np.ndarray, ...]:
    """The constants of `_body_block_hessian`: the signed sums that take the cables' 3 × 3
    stiffnesses to the four parts of every 5 × 5 block, for the bodies and for the body pairs joined
    by a cable (lower body first), each as cables and coefficients (`_slots`); and the bodies of
    each block's rows and of its columns (blocks,), whose normals multiply it."""
    n_nodes, n_rods, n_cables = kernel.n_nodes, kernel.n_rods, kernel.ci.size
    body = body_of_nodes(n_nodes, n_rods)
    n_bodies = n_nodes - n_rods
    sign = np.ones(n_nodes)  # σ: a rod's rotation coordinates move its first end by −V w, its second by +V w
    sign[0 : 2 * n_rods : 2] = -1.0
    h = np.where(np.arange(n_bodies) < n_rods, _SQRT_HALF, 1.0)  # a body's translation share per node
    swap = body[kernel.ci] > body[kernel.cj]
    lo, hi = np.where(swap, kernel.cj, kernel.ci), np.where(swap, kernel.ci, kernel.cj)
    pairs, pair = np.unique(np.stack([body[lo], body[hi]], axis=1), axis=0, return_inverse=True)
    sums = np.zeros((4, n_bodies + pairs.shape[0], n_cables))
    cables = np.arange(n_cables)
    for end in (lo, hi):  # diagonal blocks: Σ over the body's cable ends of Q_nᵀ K_c Q_n
        b = body[end]
        sums[:, b, cables] += np.stack([h[b] ** 2, h[b] * sign[end], h[b] * sign[end], np.ones(n_cables)])
    row = n_bodies + pair.ravel()  # the pairs' blocks: −Σ over their cables of Q_loᵀ K_c Q_hi
    sums[:, row, cables] = -np.stack([h[body[lo]] * h[body[hi]], h[body[lo]] * sign[hi], h[body[hi]] * sign[lo],
                                      sign[lo] * sign[hi]])  # fmt: skip
    bodies = np.arange(n_bodies)
    return (*_slots(sums[:, :n_bodies]), *_slots(sums[:, n_bodies:]), np.concatenate([bodies, pairs[:, 0]]),
            np.concatenate([bodies, pairs[:, 1]]))  # fmt: skip


def _slots(sums: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sparse form of signed sums (4, K, C) over the cables: the cables of each row (K, S), the
    ones a row has fewer padded with C (a zero stiffness), and their coefficients (K, 4, S)."""
    used = (sums != 0).any(axis=0)
    cables = np.full((used.shape[0], max(1, int(used.sum(axis=1).max()))), used.shape[1], dtype=np.intp)
    coefficients = np.zeros((used.shape[0], 4, cables.shape[1]))
    for k, row in enumerate(used):
        cables[k, : row.sum()] = np.flatnonzero(row)
        coefficients[k, :, : row.sum()] = sums[:, k, row]
    return cables, coefficients


_MATMUL_BATCH = 2  # up to this many shapes, the blocks' small products are matrix products, above einsums
_OUTER_ROW, _OUTER_COL = np.divmod(np.arange(9), 3)  # row and column of each entry of a flat 3 × 3 block


def _products(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> np.ndarray:
    """out (K, i, l, B) = a (K, i, j, B) @ b (K, j, l, B) for every block and shape (batch last): one
    matmul over the (K, B) small matrices for a shape or two (little cost per matrix), an einsum
    for larger batches (long inner loops over the shapes)."""
    if a.shape[-1] <= _MATMUL_BATCH:
        np.matmul(a.transpose(0, 3, 1, 2), b.transpose(0, 3, 1, 2), out=out.transpose(0, 3, 1, 2))
    else:
        np.einsum("kijb,kjlb->kilb", a, b, out=out)
    return out


def _body_block_hessian(
    kernel: Kernel, frame: RodFrame, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """Tᵀ H T from the cables' 3 × 3 stiffnesses K_c = a u uᵀ + d I (a = k − d, d = T/L), the batch
    the last axis throughout (long inner loops at any batch size). A node's map is Q_n = [h I | σ V]
    (h = √½ on a rod and 1 for a free node, V the rod's scaled normals (3 × 2), zero for a free
    node), so the block of bodies r and s is [[h_r h_s A₀, h_r A₁ V_s], [h_s V_rᵀ A₂, V_rᵀ A₃ V_s]]
    with A₀ … A₃ signed sums of the K_c between them (`_body_assembly`: two batched products over
    the few cables of each block), then three products with the normals; the pairs' blocks are
    written above and, transposed, below the diagonal. Each rod's geometric term −λ ∇²g is −2λ on
    its two rotation coordinates. Returned as a view of an (m, m, B) array: the solvers copy each
    matrix anyway."""
    body_cables, body_sums, pair_cables, pair_sums, left, right = _body_assembly(kernel)
    batch, size, n_cables, n_rods, n_bodies = x.shape[0], frame.size, kernel.ci.size, kernel.n_rods, frame.n_bodies
    n_blocks = left.size
    xt = np.ascontiguousarray(x.transpose(1, 2, 0))  # (N, 3, B)
    vectors = xt.take(kernel.cj, axis=0) - xt.take(kernel.ci, axis=0)  # (C, 3, B)
    squares = np.einsum("ckb,ckb->cb", vectors, vectors) if batch > _MATMUL_BATCH else dot(vectors, vectors, axis=1)
    lengths = np.sqrt(squares)
    stretch = lengths - slack_length.T
    keff = kernel.keff[:, None]
    density = keff * np.maximum(stretch, 0.0) / np.maximum(lengths, TINY)
    axial = keff * (stretch > 0) - density
    unit = vectors / lengths[:, None]
    stiffness = np.empty((n_cables + 1, 9, batch))  # (C + 1, 3 × 3, B), the last one zero (padding)
    scaled = axial[:, None] * unit
    np.multiply(unit.take(_OUTER_ROW, axis=1), scaled.take(_OUTER_COL, axis=1), out=stiffness[:n_cables])
    stiffness[:n_cables, ::4] += density[:, None]
    stiffness[n_cables] = 0.0
    stiffness = stiffness.reshape(n_cables + 1, 9 * batch)
    parts = np.empty((n_blocks, 4, 9 * batch))
    np.matmul(body_sums, stiffness.take(body_cables, axis=0), out=parts[:n_bodies])
    np.matmul(pair_sums, stiffness.take(pair_cables, axis=0), out=parts[n_bodies:])
    if batch == 1:
        return _one_shape_matrix(kernel, frame, parts.reshape(n_blocks, 2, 2, 3, 3), lam[0], left, right)
    tt, tr, rt, rr = (parts[:, k].reshape(n_blocks, 3, 3, batch) for k in range(4))
    normals = np.zeros((n_bodies, 3, 2, batch))
    normals[:n_rods] = frame.normals.transpose(1, 2, 3, 0)
    rows, cols = normals.take(left, axis=0), normals.take(right, axis=0)
    blocks = np.empty((n_blocks, 5, 5, batch))
    blocks[:, :3, :3] = tt
    rows = rows.transpose(0, 2, 1, 3)  # V_rᵀ
    _products(tr, cols, blocks[:, :3, 3:])
    _products(rows, rt, blocks[:, 3:, :3])
    _products(rows, _products(rr, cols, np.empty(cols.shape)), blocks[:, 3:, 3:])
    twice = 2.0 * lam.T
    blocks[:n_rods, 3, 3] -= twice
    blocks[:n_rods, 4, 4] -= twice
    matrix = np.zeros((n_bodies, 5, n_bodies, 5 * batch))  # (m, m, B): a block's rows are runs of 5B numbers
    matrix[left, :, right] = blocks.reshape(n_blocks, 5, 5 * batch)
    matrix[right[n_bodies:], :, left[n_bodies:]] = blocks[n_bodies:].transpose(0, 2, 1, 3).reshape(-1, 5, 5 * batch)
    return matrix.reshape(size, size, batch).transpose(2, 0, 1)


@lru_cache(maxsize=64)
def _block_maps(n_blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """(K, 5, 6) and (K, 6, 5): diag(I, ·) templates whose lower right corner takes a body's Vᵀ (2 × 3) or V (3 × 2)."""
    left, right = np.zeros((n_blocks, 5, 6)), np.zeros((n_blocks, 6, 5))
    left[:, :3, :3] = right[:, :3, :3] = np.eye(3)
    return left, right


def _one_shape_matrix(kernel: Kernel, frame: RodFrame, parts: np.ndarray, lam: np.ndarray, left: np.ndarray,
                      right: np.ndarray) -> np.ndarray:  # fmt: skip
    """`_body_block_hessian`'s blocks and matrix (1, m, m) for one shape from its signed sums `parts`
    (K, 2, 2, 3, 3: A₀ A₁ / A₂ A₃ per block) and `lam` (R,): each block is diag(I, V_rᵀ) [[A₀, A₁], [A₂, A₃]]
    diag(I, V_s), two stacked products instead of four, and the matrix is written in its final layout.
    `left`, `right` (K,): each block's two bodies (`_body_assembly`)."""
    n_blocks, n_rods, n_bodies = left.size, kernel.n_rods, frame.n_bodies
    whole = parts.transpose(0, 1, 3, 2, 4).reshape(n_blocks, 6, 6)
    normals = np.zeros((n_bodies, 3, 2))
    normals[:n_rods] = frame.normals[0]
    rows, cols = (template.copy() for template in _block_maps(n_blocks))
    rows[:, 3:, 3:] = normals.take(left, axis=0).transpose(0, 2, 1)
    cols[:, 3:, 3:] = normals.take(right, axis=0)
    blocks = np.matmul(np.matmul(rows, whole), cols)
    twice = 2.0 * lam
    blocks[:n_rods, 3, 3] -= twice
    blocks[:n_rods, 4, 4] -= twice
    matrix = np.zeros((n_bodies, 5, n_bodies, 5))
    matrix[left, :, right] = blocks
    matrix[right[n_bodies:], :, left[n_bodies:]] = blocks[n_bodies:].transpose(0, 2, 1)
    return matrix.reshape(1, frame.size, frame.size)


def _cable_block_hessian(
    kernel: Kernel, frame: RodFrame, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """Tᵀ H T assembled from 5 × 5 blocks directly (no 3N × 3N matrix). Per cable with unit vector
    u, tension T, length L, taut stiffness k: K_c = a u uᵀ + d I (a = k − d, d = T/L) between its
    end nodes with maps Q_i, Q_j gives the blocks Q_iᵀ K_c Q_i, Q_jᵀ K_c Q_j, −Q_iᵀ K_c Q_j and its
    transpose. With p = Qᵀ u these are a p_i p_iᵀ + d Q_iᵀ Q_i, …, −(a p_i p_jᵀ + d Q_iᵀ Q_j); the d QᵀQ
    terms of one node are summed first (Σ d over its cables × Q_nᵀ Q_n). Each rod's geometric term
    −λ ∇²g is −2λ on its two rotation coordinates."""
    batch, size, n_cables = x.shape[0], frame.size, kernel.ci.size
    state = cable_state(kernel, x, slack_length)
    unit = state.vectors / state.lengths[..., None]
    axial = (kernel.keff * (state.tensions > 0) - state.density)[..., None]
    first, second = frame.maps.take(kernel.ci, axis=1), frame.maps.take(kernel.cj, axis=1)  # (B, C, 3, 5)
    p_first = np.matmul(unit[:, :, None, :], first)[:, :, 0]  # (B, C, 5): uᵀ Q
    p_second = np.matmul(unit[:, :, None, :], second)[:, :, 0]
    n_blocks = 4 * n_cables + kernel.n_nodes
    weights = np.empty((batch, 25 * n_blocks + 2 * kernel.n_rods))  # in the order of `_reduced_assembly`
    cables = weights[:, : 100 * n_cables].reshape(batch, 4, n_cables, 25)  # flat 5 × 5 blocks
    a_first = (axial * p_first)[..., :, None]
    outer = cables.reshape(batch, 4, n_cables, 5, 5)  # the outer products, broadcast into place
    np.multiply(a_first, p_first[..., None, :], out=outer[:, 0])
    np.multiply((axial * p_second)[..., :, None], p_second[..., None, :], out=outer[:, 1])
    np.multiply(a_first, p_second[..., None, :], out=outer[:, 2])
    gram = np.matmul(first.transpose(0, 1, 3, 2), second).reshape(batch, n_cables, 25)
    cables[:, 2] += state.density[..., None] * gram
    np.negative(cables[:, 2], out=cables[:, 2])
    outer[:, 3] = outer[:, 2].transpose(0, 1, 3, 2)  # (j, i) = (i, j)ᵀ
    maps = frame.maps
    nodes = weights[:, 100 * n_cables : 25 * n_blocks].reshape(batch, kernel.n_nodes, 5, 5)
    np.matmul(maps.transpose(0, 1, 3, 2), maps, out=nodes)
    nodes *= (state.density @ kernel.abs_incidence)[..., None, None]
    np.multiply(np.repeat(lam, 2, axis=1), -2.0, out=weights[:, 25 * n_blocks :])
    indices = _reduced_assembly(kernel)
    if batch == 1:
        return np.bincount(indices, weights=weights[0], minlength=size * size).reshape(1, size, size)
    matrix = np.empty((batch, size * size))
    for b in range(batch):  # shape by shape: one batch-wide bincount needs indices and bins B times over
        matrix[b] = np.bincount(indices, weights=weights[b], minlength=size * size)
    return matrix.reshape(batch, size, size)


def constraint_jacobian(kernel: Kernel, x: np.ndarray) -> np.ndarray:
    """(B, R, 3N): ∂g/∂x, rows −r at the first rod end and +r at the second (r = x_b − x_a)."""
    batch, n = x.shape[0], kernel.n_nodes
    ends = x[:, : 2 * kernel.n_rods].reshape(batch, kernel.n_rods, 2, 3)
    axis = ends[:, :, 1] - ends[:, :, 0]
    jac = np.zeros((batch, kernel.n_rods, n, 3))
    rods = np.arange(kernel.n_rods)
    jac[:, rods, 2 * rods] = -axis
    jac[:, rods, 2 * rods + 1] = axis
    return jac.reshape(batch, kernel.n_rods, 3 * n)


def _norms(forces: np.ndarray) -> np.ndarray:
    """(B,) N: the 2-norm of each shape's node forces (B, N, 3)."""
    flat = forces.reshape(forces.shape[0], -1)
    return np.sqrt(dot(flat, flat))


def _solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solutions (B, m) of matrix (B, m, m) · ξ = rhs (B, m); zero rows (no step) where a matrix is
    singular."""
    try:
        return np.linalg.solve(matrix, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.zeros(rhs.shape)
        for b in range(matrix.shape[0]):
            with contextlib.suppress(np.linalg.LinAlgError):
                out[b] = np.linalg.solve(matrix[b], rhs[b])
        return out


def polish(
    kernel: Kernel,
    x: np.ndarray,
    slack_length: np.ndarray,
    tol: float,
    max_steps: int,
    external: np.ndarray | None = None,
    start: Evaluation | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, Evaluation]:
    """Newton in rod coordinates from shapes x (B, N, 3) to residual ≤ tol N (`_polish`), in
    chunks of shapes small enough that the matrices stay within a few tens of MB. `start`: the
    evaluation at x when the caller has it (the relaxation keeps it where a shape stops)."""
    ext = None if external is None else np.broadcast_to(external, x.shape)
    parts = [_polish(kernel, x[s], slack_length[s], tol, max_steps, None if ext is None else ext[s],
                     None if start is None else start.take(s))
             for s in chunks(x.shape[0], (3 * kernel.n_nodes) ** 2)]  # fmt: skip
    if len(parts) == 1:
        return parts[0]
    return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]), Evaluation.joined([p[3] for p in parts]))  # fmt: skip


_DAMPING = (1e-9, 1e3)  # Newton's damping: start (× the largest cable stiffness), growth after a failed step
_CHORD_SIZE = 200  # rod coordinates from which a factorisation is reused (below, a fresh solve costs less)
_CHORD_RATE = 0.2  # a reused factorisation's step must shrink the residual's 2-norm this much, else refactorise
_MECHANISM_FRACTION = 1e-7  # a softer mode makes a matrix too near a mechanism to reuse (as `rigidity`)
_CHORD_STEPS = 4  # steps per allowed Newton matrix (`max_steps`), on average, at most
_FLIP_RANK = 8  # at most this many cables gone slack or taut since a factorisation are corrected for (Woodbury)


def _newton_matrix(kernel: Kernel, frame: RodFrame, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray,
                   diagonal: np.ndarray, lift: np.ndarray | None) -> np.ndarray:  # fmt: skip
    """(K, m, m) N/m: Tᵀ H T + diagonal · I + lift · G Gᵀ (diagonal, lift (K,) N/m; None: no lift), G the rigid motions
    in rod coordinates and the free nodes' padding. The equations do not fix rigid motions; away from
    equilibrium Tᵀ H T is slightly indefinite along the rotations, and the lift (the stiffest cable's k)
    makes the matrix positive definite at any stable shape, so that it has a Cholesky factor. Internal
    forces do no work on rigid motions (Tᵀ f ⟂ G), so the step is the least-norm Newton step. `diagonal`:
    the damping ε, less the mechanism floor where the matrix is to be factorised."""
    matrix = reduced_hessian(kernel, frame, x, slack_length, lam)
    matrix[:, frame.diagonal, frame.diagonal] += diagonal[:, None]
    if lift is not None and lift.any():
        rigid = reduced_rigid_basis(frame, x, kernel.rod_lengths)
        if lift.size == 1:  # one shape: G Gᵀ as a symmetric rank-6 product (BLAS syrk), added in place
            scaled = np.sqrt(lift[0]) * rigid[0]
            matrix[0] += scaled @ scaled.T
        else:
            matrix += np.matmul(lift[:, None, None] * rigid, rigid.transpose(0, 2, 1))
        matrix[:, frame.padding, frame.padding] += lift[:, None]
    return matrix


def _flip_corrected(kernel: Kernel, factors: Factors, rows: np.ndarray, frame: RodFrame, x: np.ndarray,
                    taut: np.ndarray, flipped: np.ndarray, rhs: np.ndarray) -> np.ndarray:  # fmt: skip
    """(K, m): M'⁻¹ rhs with M the factorised matrices `rows` (K,) and M' = M + Σ_c Δa_c w_c w_cᵀ over
    the cables that went taut or slack since (`flipped` (K, C), `taut` (K, C) their state now, at
    shapes x (K, N, 3) in `frame`): a tension-only cable's axial stiffness jumps by ±k there (Δa_c),
    along w_c = Tᵀ(e_j − e_i) ⊗ u_c. Woodbury's identity needs the factor only: M'⁻¹ = M⁻¹ − Z (D⁻¹ +
    Wᵀ Z)⁻¹ Zᵀ with Z = M⁻¹ W, one blocked solve with 1 + r right-hand sides (r ≤ `_FLIP_RANK`)."""
    count, rank, n_nodes = rows.size, int(flipped.sum(axis=1).max()), kernel.n_nodes
    if count == 1:  # one shape: its flipped cables, no sorting, no padding lanes
        cables, used = np.flatnonzero(flipped[0])[None], None
    else:
        cables = np.argsort(~flipped, axis=1, kind="stable")[:, :rank]  # (K, r): each shape's flipped cables first
        used = np.take_along_axis(flipped, cables, axis=1)
    offset = n_nodes * np.arange(count)[:, None]  # rows of the shapes' nodes in (K N, 3)
    ci, cj = kernel.ci[cables] + offset, kernel.cj[cables] + offset
    points = x.reshape(-1, 3)
    unit = points.take(cj, axis=0) - points.take(ci, axis=0)
    scale = 1.0 / np.sqrt(np.einsum("kra,kra->kr", unit, unit))
    if used is not None:
        scale *= used  # padding lanes: zero columns
    unit *= scale[..., None]
    jump = np.where(np.take_along_axis(taut, cables, axis=1), 1.0, -1.0) * kernel.keff[cables]
    if used is not None:
        jump[~used] = 1.0
    body = np.tile(body_of_nodes(n_nodes, kernel.n_rods), count)
    maps = frame.maps.reshape(-1, 3, 5)
    columns = np.zeros((count, rank, frame.n_bodies, 5))
    shape, lane = np.arange(count)[:, None], np.arange(rank)[None, :]
    columns[shape, lane, body[ci]] = np.einsum("krab,kra->krb", maps.take(ci, axis=0), unit)
    columns[shape, lane, body[cj]] -= np.einsum("krab,kra->krb", maps.take(cj, axis=0), unit)  # after: same body adds
    w = columns.reshape(count, rank, frame.size)  # (K, r, m): the w_c as rows
    solved = factors.solve(rows, np.concatenate([rhs[..., None], w.transpose(0, 2, 1)], axis=2))
    y, z = solved[..., 0], solved[..., 1:]
    small = np.matmul(w, z)
    diagonal = np.arange(rank)
    small[:, diagonal, diagonal] += 1.0 / jump
    try:
        coefficients = np.linalg.solve(small, np.matmul(w, y[..., None]))
    except np.linalg.LinAlgError:  # a singular correction: the plain chord step (the rate then asks for a new factor)
        return y
    return y - np.matmul(z, coefficients)[..., 0]


def _polish(
    kernel: Kernel,
    x: np.ndarray,
    slack_length: np.ndarray,
    tol: float,
    max_steps: int,
    external: np.ndarray | None = None,
    start: Evaluation | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, Evaluation]:
    """Newton in rod coordinates from shapes x (B, N, 3) to residual ≤ tol N (`start`: the
    evaluation at x, if known).

    Each step solves (Tᵀ H T + εI) ξ = Tᵀ f (5 unknowns per rod, `onboard.physics.rod_coordinates`)
    with H the Hessian of the Lagrangian at the least-squares rod compressions and f the node
    forces, moves the nodes by T ξ and projects onto exact rod lengths; the step is halved up to
    three times until the 2-norm of the residual falls. Where no fraction improves with a fresh
    matrix (very soft modes make the Newton step overshoot) the shape's damping ε grows a
    thousandfold and the step is tried again (Levenberg–Marquardt); after a success it shrinks
    back. A shape whose damping passes the largest cable stiffness, or that has used `max_steps`
    matrices, is handed back.

    Large structures (≥ `_CHORD_SIZE` rod coordinates, no external forces) run chord Newton: the
    matrix, lifted along the rigid motions (`_newton_matrix`), is factorised once (Cholesky,
    `cholesky.Factors`) and the factor reused while each step shrinks the residual fivefold
    (`_CHORD_RATE`); the rod coordinates turn with the rods meanwhile. Cables that went taut or slack
    since the factorisation (the tension-only kink, where a stale matrix is most wrong) are corrected
    for by a rank update of the factor (`_flip_corrected`), and a poor step that flipped cables is
    retried once so before a new factor is made. A shape whose matrix is not positive definite is
    solved afresh every step. Returns the new positions (rods exact), a (B,)
    bool of shapes that reached tol, the number of steps each took, and the evaluation at the
    returned positions.
    """
    x = x.copy()
    batch = x.shape[0]
    current = evaluate(kernel, x, slack_length, external) if start is None else start
    solved = current.worst <= tol
    failed = np.zeros(batch, dtype=bool)
    steps = np.zeros(batch, dtype=np.int64)
    stiffest, unknowns = float(kernel.keff.max()), 5 * (kernel.n_nodes - kernel.n_rods)
    chord = external is None and unknowns >= _CHORD_SIZE
    floor = _MECHANISM_FRACTION * stiffest
    damping = np.full(batch, _DAMPING[0] * stiffest)
    factors = Factors(batch, unknowns) if chord else None
    normals = np.empty((batch, kernel.n_rods, 3, 2))  # each shape's rotation directions, carried along
    stale = np.ones(batch, dtype=bool)  # factorise before the next step (always without chord)
    direct = np.zeros(batch, dtype=bool)  # no Cholesky factor: solved afresh every step
    matrices = np.zeros(batch, dtype=np.int64)
    taut = np.zeros((batch, kernel.ci.size), dtype=bool)  # the cables taut where each shape's factor was made
    retried = np.zeros(batch, dtype=bool)  # a poor step after cables flipped was given one corrected retry
    for step in range(_CHORD_STEPS * max_steps):
        work = (~solved & ~failed & ~(stale & (matrices >= max_steps))).nonzero()[0]
        if not work.size:
            break
        if work.size == batch:  # the whole batch, read in place: the line search writes only rows it is done with
            xw, sw, now, rows_of = x, slack_length, current, slice(None)
        else:
            xw, sw, now, rows_of = x[work], slack_length[work], current.take(work), work
        frame = RodFrame.at(xw, kernel.n_rods, normals[rows_of] if chord and step else None)
        rhs = frame.reduce(now.residual)
        fresh = stale[rows_of].copy()  # stale changes at the end of the step
        matrices[rows_of] += fresh
        if chord:
            normals[rows_of] = frame.normals
            xi = np.empty_like(rhs)
            if fresh.any():
                rows = np.nonzero(fresh)[0]
                part = frame if rows.size == work.size else RodFrame(frame.maps[rows], kernel.n_rods)
                args = (kernel, part, xw[rows], sw[rows], now.compression[rows] / kernel.rod_lengths)
                epsilon = damping[work[rows]]
                lifted = ~direct[work[rows]]  # direct: the plain Newton matrix
                # factorised only where clearly stable: the lifted matrix less the mechanism floor positive definite
                matrix = _newton_matrix(*args, epsilon - np.where(lifted, floor, 0.0), np.where(lifted, stiffest, 0.0))
                shifted = matrix if lifted.all() else matrix[lifted]
                direct[work[rows[lifted]]] = ~factors.store(work[rows[lifted]], shifted)
                taut[work[rows]] = now.tensions[rows] > 0
                retried[work[rows]] = False
                unfactored = direct[work[rows]]
                if (unfactored & lifted).any():  # not positive definite: plain Newton from now on, as without chord
                    matrix[unfactored] = _newton_matrix(*args, epsilon, np.zeros(rows.size))[unfactored]
                if unfactored.any():
                    xi[rows[unfactored]] = _solve(matrix[unfactored], rhs[rows[unfactored]])
            reused = np.nonzero(~direct[rows_of])[0]  # the rows of work with a factor
            if reused.size:
                every = reused.size == work.size  # all of them: whole arrays, no gathers
                taut_now = (now.tensions if every else now.tensions[reused]) > 0
                flipped = taut_now != (taut[rows_of] if every else taut[work[reused]])
                counts = np.count_nonzero(flipped, axis=1)
                few = (counts > 0) & (counts <= _FLIP_RANK)
                plain = reused[~few]
                if plain.size:
                    xi[plain] = factors.solve(work[plain], rhs[plain])
                if every and few.all():  # cables gone taut or slack since the factorisations: their rank-r corrections
                    xi = _flip_corrected(kernel, factors, work, frame, xw, taut_now, flipped, rhs)
                elif few.any():
                    corrected = reused[few]
                    part = RodFrame(frame.maps[corrected], kernel.n_rods)
                    xi[corrected] = _flip_corrected(kernel, factors, work[corrected], part, xw[corrected],
                                                    taut_now[few], flipped[few], rhs[corrected])  # fmt: skip
        else:  # plain Newton: a fresh matrix every step
            lam = now.compression / kernel.rod_lengths
            xi = _solve(_newton_matrix(kernel, frame, xw, sw, lam, damping[rows_of], None), rhs)
        delta = frame.expand(xi)
        before = _norms(now.residual)
        rate = np.full(work.size, np.inf)  # residual after / before the accepted step; inf: none accepted
        pending = np.arange(work.size)  # rows without an accepted step
        for fraction in (1.0, 0.5, 0.25, 0.125):
            rows = slice(None) if pending.size == work.size else pending  # all rows: views, not copies
            trial = xw[rows] + fraction * delta[rows]
            project_rods(kernel, trial)
            after = evaluate(kernel, trial, sw[rows], None if external is None else external[work[rows]])
            size = _norms(after.residual)
            better = np.isfinite(after.worst) & (size < before[rows])
            if work.size == batch and np.count_nonzero(better) == batch:  # every shape takes its step: whole arrays
                x, current = trial, after
            else:
                take = work[pending[better]]
                x[take] = trial[better]
                current.put(take, after, better)
            rate[pending[better]] = size[better] / before[pending[better]]
            pending = pending[~better]
            if not pending.size:
                break
        steps[rows_of] += 1
        kept, missed = damping[rows_of], np.isinf(rate)
        damping[rows_of] = np.where(missed, np.where(fresh, kept * _DAMPING[1], kept),
                                 np.maximum(kept / _DAMPING[1], _DAMPING[0] * stiffest))  # fmt: skip
        if chord:  # a poor step that flipped cables gets one retry with the corrected factor before a new one
            poor = rate > _CHORD_RATE
            moved = np.isfinite(rate) & ((current.tensions[rows_of] > 0) != taut[rows_of]).any(axis=1)
            retry = poor & moved & ~retried[rows_of] & ~direct[rows_of]
            retried[rows_of] |= retry
            stale[rows_of] = direct[rows_of] | (poor & ~retry)
        failed |= damping > stiffest
        solved |= current.worst <= tol
    return x, solved, steps, current
