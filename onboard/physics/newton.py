"""Constrained Newton polish of nearly relaxed shapes, and the tangent matrices it needs.

Unknowns per shape: node positions x (3N) and one multiplier per rod, λ (N/m, rod compression
divided by rod length). Equations: F(x) + Jᵀλ = 0 (cable forces balanced by rod forces) and
g(x) = ½(|x_b − x_a|² − L²) = 0 (rod lengths). The Jacobian is the KKT matrix
[[−H, Jᵀ], [J, 0]] with H = K_T − Σ λ_r ∇²g_r the Hessian of the Lagrangian; a tiny −εI keeps
it regular along rigid motions (which the equations do not fix). A step is halved up to three
times until the residual falls; a shape that does not improve is handed back.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.physics.mechanics import Kernel, cable_state, node_forces, project_rods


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
    """(B, 3N, 3N) N/m: K_T − Σ λ_r ∇²g_r, the tangent stiffness with the rods' geometric term.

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


def _equations(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """KKT residual (B, 3N + R), out-of-balance measure (B,) N, and the multipliers used (B, R).

    Without `lam`, the least-squares rod multipliers of the current forces are used."""
    batch, two_r = x.shape[0], 2 * kernel.n_rods
    forces = node_forces(kernel, x, cable_state(kernel, x, slack_length))
    axis = x[:, 1:two_r:2] - x[:, 0:two_r:2]
    squared = (axis * axis).sum(axis=-1)
    first, second = forces[:, 0:two_r:2], forces[:, 1:two_r:2]
    compression_density = 0.5 * ((first - second) * axis).sum(axis=-1) / squared  # N/m
    lam = compression_density if lam is None else lam
    best = compression_density[..., None] * axis
    worst = np.maximum(((first - best) ** 2).sum(axis=-1).max(axis=1), ((second + best) ** 2).sum(axis=-1).max(axis=1))
    if kernel.n_nodes > two_r:
        worst = np.maximum(worst, (forces[:, two_r:] ** 2).sum(axis=-1).max(axis=1))
    balance = forces
    balance[:, 0:two_r:2] -= lam[..., None] * axis
    balance[:, 1:two_r:2] += lam[..., None] * axis
    gap = 0.5 * (squared - kernel.rod_lengths**2)
    return np.concatenate([balance.reshape(batch, 3 * kernel.n_nodes), gap], axis=1), np.sqrt(worst), lam


def polish(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, tol: float, max_steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton from shapes x (B, N, 3) to residual ≤ tol N.

    Returns the new positions (rods exact), a (B,) bool of shapes that reached tol, and the
    number of Newton steps each took. Candidate steps are projected onto exact rod lengths
    before they are judged, so the accepted point needs no second evaluation.
    """
    x = x.copy()
    batch, n = x.shape[0], kernel.n_nodes
    equations, measure, lam = _equations(kernel, x, slack_length)
    solved = measure <= tol
    failed = np.zeros(batch, dtype=bool)
    steps = np.zeros(batch, dtype=np.int64)
    regular = 1e-9 * float(kernel.keff.max())
    size = 3 * n + kernel.n_rods
    for _ in range(max_steps):
        work = np.nonzero(~solved & ~failed)[0]
        if not work.size:
            break
        xw, lw, sw = x[work], lam[work], slack_length[work]
        matrix = np.zeros((work.size, size, size))
        jac = constraint_jacobian(kernel, xw)
        matrix[:, : 3 * n, : 3 * n] = -lagrangian_hessian(kernel, xw, sw, lw) - regular * np.eye(3 * n)
        matrix[:, : 3 * n, 3 * n :] = jac.transpose(0, 2, 1)
        matrix[:, 3 * n :, : 3 * n] = jac
        try:
            delta = np.linalg.solve(matrix, -equations[work][..., None])[..., 0]
        except np.linalg.LinAlgError:
            failed[work] = True
            break
        before = np.linalg.norm(equations[work], axis=1)
        pending = np.ones(work.size, dtype=bool)
        for fraction in (1.0, 0.5, 0.25, 0.125):
            rows = np.nonzero(pending)[0]
            if not rows.size:
                break
            trial = xw[rows] + fraction * delta[rows, : 3 * n].reshape(-1, n, 3)
            project_rods(kernel, trial)
            trial_lam = lw[rows] + fraction * delta[rows, 3 * n :]
            trial_eq, trial_measure, _ = _equations(kernel, trial, sw[rows], trial_lam)
            better = np.isfinite(trial_measure) & (np.linalg.norm(trial_eq, axis=1) < before[rows])
            take = work[rows[better]]
            x[take], lam[take], equations[take], measure[take] = (
                trial[better], trial_lam[better], trial_eq[better], trial_measure[better])  # fmt: skip
            pending[rows[better]] = False
        steps[work] += 1
        failed[work[pending]] = True
        solved |= measure <= tol
    return x, solved, steps
