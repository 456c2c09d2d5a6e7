"""Constrained Newton polish of nearly relaxed shapes, and the tangent matrices it needs.

Unknowns per shape: node positions x (3N) and one multiplier per rod, λ (N/m, rod compression
divided by rod length). Equations: F(x) + Jᵀλ = 0 (cable forces balanced by rod forces) and
g(x) = ½(|x_b − x_a|² − L²) = 0 (rod lengths). The Jacobian is the KKT matrix
[[−H, Jᵀ], [J, 0]] with H = K_T − Σ λ_r ∇²g_r the Hessian of the Lagrangian; a tiny −εI keeps
it regular along rigid motions (which the equations do not fix). A step is halved up to three
times until the residual falls; a shape that does not improve is handed back.
"""

from __future__ import annotations

import numpy as np

from onboard.mechanics import (
    Kernel,
    cable_state,
    node_forces,
    out_of_balance,
    project_rods,
    rod_axes,
)


def lagrangian_hessian(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """(B, 3N, 3N) N/m: K_T − Σ λ_r ∇²g_r, the tangent stiffness with the rods' geometric term."""
    batch, n = x.shape[0], kernel.n_nodes
    state = cable_state(kernel, x, slack_length)
    unit = state.vectors / state.lengths[..., None]
    outer = unit[..., :, None] * unit[..., None, :]
    taut = (state.tensions > 0).astype(x.dtype)
    material = (kernel.keff * taut)[..., None, None] * outer
    geometric = state.density[..., None, None] * (np.eye(3) - outer)
    block = material + geometric  # (B, C, 3, 3)
    tangent = np.zeros((batch, n, n, 3, 3))
    tangent[:, np.arange(n), np.arange(n)] = np.einsum("cn,bcij->bnij", kernel.abs_incidence, block)
    tangent[:, kernel.ci, kernel.cj] = -block
    tangent[:, kernel.cj, kernel.ci] = -block
    a, b = np.arange(0, 2 * kernel.n_rods, 2), np.arange(1, 2 * kernel.n_rods, 2)
    identity = lam[..., None, None] * np.eye(3)
    tangent[:, a, a] -= identity
    tangent[:, b, b] -= identity
    tangent[:, a, b] += identity
    tangent[:, b, a] += identity
    return tangent.transpose(0, 1, 3, 2, 4).reshape(batch, 3 * n, 3 * n)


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
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, lam: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Residual vector (B, 3N + R) of the KKT equations, and the out-of-balance measure (B,) N."""
    batch = x.shape[0]
    state = cable_state(kernel, x, slack_length)
    forces = node_forces(kernel, x, state)
    ends = x[:, : 2 * kernel.n_rods].reshape(batch, kernel.n_rods, 2, 3)
    axis = ends[:, :, 1] - ends[:, :, 0]
    balance = forces.copy()
    rods = balance[:, : 2 * kernel.n_rods].reshape(batch, kernel.n_rods, 2, 3)
    rods[:, :, 0] -= lam[..., None] * axis
    rods[:, :, 1] += lam[..., None] * axis
    gap = 0.5 * (np.einsum("brk,brk->br", axis, axis) - kernel.rod_lengths**2)
    residual, _ = out_of_balance(kernel, forces, rod_axes(kernel, x))
    measure = np.sqrt(np.einsum("bnk,bnk->bn", residual, residual).max(axis=1))
    return np.concatenate([balance.reshape(batch, 3 * kernel.n_nodes), gap], axis=1), measure


def polish(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, tol: float, max_steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton from shapes x (B, N, 3) to residual ≤ tol N.

    Returns the new positions (rods exact), a (B,) bool of shapes that reached tol, and the
    number of Newton steps each took.
    """
    x = x.copy()
    batch, n = x.shape[0], kernel.n_nodes
    state = cable_state(kernel, x, slack_length)
    _, compression = out_of_balance(kernel, node_forces(kernel, x, state), rod_axes(kernel, x))
    lam = compression / kernel.rod_lengths
    equations, measure = _equations(kernel, x, slack_length, lam)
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
        norm_before = np.linalg.norm(equations[work], axis=1)
        accepted = np.zeros(work.size, dtype=bool)
        trial_x, trial_l = xw.copy(), lw.copy()
        trial_eq, trial_measure = equations[work].copy(), measure[work].copy()
        for fraction in (1.0, 0.5, 0.25, 0.125):
            pending = ~accepted
            if not pending.any():
                break
            cand_x = xw[pending] + fraction * delta[pending, : 3 * n].reshape(-1, n, 3)
            cand_l = lw[pending] + fraction * delta[pending, 3 * n :]
            cand_eq, cand_measure = _equations(kernel, cand_x, sw[pending], cand_l)
            better = np.isfinite(cand_measure) & (np.linalg.norm(cand_eq, axis=1) < norm_before[pending])
            slots = np.nonzero(pending)[0][better]
            trial_x[slots], trial_l[slots] = cand_x[better], cand_l[better]
            trial_eq[slots], trial_measure[slots] = cand_eq[better], cand_measure[better]
            accepted[slots] = True
        steps[work] += 1
        failed[work[~accepted]] = True
        project_rods(kernel, trial_x)
        moved = work[accepted]
        if not moved.size:
            break
        x[moved], lam[moved] = trial_x[accepted], trial_l[accepted]
        equations[moved], measure[moved] = _equations(kernel, x[moved], slack_length[moved], lam[moved])
        solved |= measure <= tol
    return x, solved, steps
