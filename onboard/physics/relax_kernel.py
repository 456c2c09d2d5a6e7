"""The solver loops behind `onboard.relax`: kinetic-damping relaxation, polish, report.

Batched over the first axis; the relaxation iterates the active (unfinished) shapes only.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.physics import newton, rigidity
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium, RelaxInputError, RelaxSettings
from tensegrity_roll.onboard.physics.mechanics import (
    Kernel,
    cable_state,
    node_forces,
    out_of_balance,
    project_rods,
    rod_axes,
)

EXACT_STIFFNESS_BATCH = 8  # batches up to this size get the exact smallest stiffness
_DIVERGED_SIZE = 1e3  # a node farther than this many structure diameters from the start: diverged


@lru_cache(maxsize=128)
def _constants(kernel: Kernel, dtype: str) -> tuple[np.ndarray, ...]:
    """The kernel's arrays the relaxation loop uses, in its precision (cached per kernel)."""
    kind = np.dtype(dtype)
    return (kernel.keff.astype(kind), kernel.force_map.astype(kind), kernel.incidence.astype(kind),
            (1.0 / kernel.rod_lengths).astype(kind)[:, None], (0.5 * kernel.rod_lengths).astype(kind)[:, None])


def _nodal_mass(kernel: Kernel, density: np.ndarray, factor: float) -> np.ndarray:
    """(B,) factor × the largest nodal stiffness Σ (k_eff + T/L) for force densities (B, C) N/m."""
    per_cable = kernel.keff + density
    nodal = per_cable @ kernel.abs_incidence
    if kernel.contact is not None:
        nodal = nodal + kernel.contact.stiffness_bound
    return factor * np.maximum(nodal.max(axis=1), np.finfo(float).tiny)


def _largest_square(residual: np.ndarray) -> np.ndarray:
    return np.einsum("bnk,bnk->bn", residual, residual).max(axis=1)


class _Batch:
    """Bookkeeping of the whole batch while active subsets are iterated."""

    def __init__(self, x: np.ndarray) -> None:
        size = x.shape[0]
        self.x = x
        self.iterations = np.zeros(size, dtype=np.int64)
        self.resets = np.zeros(size, dtype=np.int64)
        self.outcome = np.array(["cap"] * size, dtype=object)


def _relaxation(
    kernel: Kernel,
    batch: _Batch,
    members: np.ndarray,
    slack_length: np.ndarray,
    settings: RelaxSettings,
    target: float,
    scale: float,
) -> None:
    """Kinetic-damping relaxation of `members` until their residual is at most `target` N.

    Finished members get outcome "ok" (target reached), "diverged" or stay "cap". The loop body
    is written for speed (about twenty small numpy operations): rods are exact after every
    projection, so their unit axes are the end differences over the rod lengths; rod ends are
    strided views (rod r joins internal nodes 2r and 2r+1); divergence and stalling are checked
    every 32 steps.
    """
    dtype = np.dtype(settings.dtype)
    active = members.copy()
    x = batch.x[active].astype(dtype)
    rest = slack_length[active].astype(dtype)
    keff, force_map, incidence, inv_rod, half_rod = _constants(kernel, settings.dtype)
    two_r = 2 * kernel.n_rods
    sqrt, matmul, maximum = np.sqrt, np.matmul, np.maximum
    v = np.zeros_like(x)
    kinetic = np.zeros(active.size, dtype=dtype)
    best = np.full(active.size, np.inf)
    target_sq = target * target
    limit_sq = (_DIVERGED_SIZE * scale) ** 2 * x.shape[1]
    budget = settings.max_iterations - batch.iterations[active]
    first_budget = int(budget.min()) if budget.size else 0
    mass = step = None  # set from the first force densities
    steps = 0
    while active.size:
        vec = matmul(incidence, x)
        length = sqrt((vec * vec).sum(axis=-1))
        density = keff * maximum(length - rest, 0.0) / length
        forces = matmul(force_map, density[..., None] * vec)
        if mass is None:
            mass = _nodal_mass(kernel, density, settings.mass_factor).astype(dtype)
            step = (0.5 / mass)[:, None, None]
        if kernel.contact is not None:
            forces += kernel.contact.forces(x[:, :two_r])
        axes = (x[:, 1:two_r:2] - x[:, 0:two_r:2]) * inv_rod
        first, second = forces[:, 0:two_r:2], forces[:, 1:two_r:2]
        push = (0.5 * ((first - second) * axes).sum(axis=-1))[..., None] * axes
        first -= push
        second += push
        worst = (forces * forces).sum(axis=-1).max(axis=1)
        finished = ~(worst > target_sq)  # NaN counts as finished, sorted out below
        if steps % 32 == 31:
            blown = ~((x * x).sum(axis=(1, 2)) < limit_sq)
            stalled = ~(worst < 0.5 * best)
            best = np.where(stalled, best, worst)
            finished |= blown | (stalled & (batch.iterations[active] + steps > settings.stall_iterations))
            worst = np.where(blown, np.nan, worst)
        if steps >= first_budget:
            finished |= steps >= budget
        if finished.any():
            done_ok = finished & (worst <= target_sq)
            diverged = finished & ~np.isfinite(worst)
            batch.iterations[active[finished]] += steps
            batch.outcome[active[done_ok]] = "ok"
            batch.outcome[active[diverged]] = "diverged"
            keep = finished & ~diverged
            batch.x[active[keep]] = x[keep]
            stay = ~finished
            if not stay.any():
                break
            active, x, v, rest, budget = active[stay], x[stay], v[stay], rest[stay], budget[stay]
            kinetic, mass, best, step = kinetic[stay], mass[stay], best[stay], step[stay]
            forces, axes, density = forces[stay], axes[stay], density[stay]
        v += step * forces
        energy = (v * v).sum(axis=(1, 2))
        peak = energy < kinetic
        if peak.any():
            batch.resets[active[peak]] += 1
            mass[peak] = _nodal_mass(kernel, density[peak], settings.mass_factor)
            restart = (0.5 / mass[peak])[:, None, None] * forces[peak]  # Eq. 5
            v[peak] = restart
            energy[peak] = (restart * restart).sum(axis=(1, 2))
            step = (1.0 / mass)[:, None, None]
        elif steps == 0:
            step = (1.0 / mass)[:, None, None]
        kinetic = energy
        x += v
        x_first, x_second = x[:, 0:two_r:2], x[:, 1:two_r:2]
        axis = x_second - x_first
        shift = (0.5 - half_rod / sqrt((axis * axis).sum(axis=-1))[..., None]) * axis
        x_first += shift
        x_second -= shift
        steps += 1


def solve(
    kernel: Kernel, actuation: np.ndarray, positions: np.ndarray, settings: RelaxSettings
) -> Equilibrium:
    """Relax every shape of the batch; see `onboard.relax.relax`."""

    x = np.ascontiguousarray(positions[:, kernel.order], dtype=float)
    ends = x[:, : 2 * kernel.n_rods].reshape(x.shape[0], kernel.n_rods, 2, 3)
    if np.any(np.linalg.norm(ends[:, :, 1] - ends[:, :, 0], axis=-1) < 1e-12):
        raise RelaxInputError("start shape has a rod whose two end nodes coincide")
    project_rods(kernel, x)
    slack_length = actuation + kernel.rest
    scale = float(np.max(kernel.rod_lengths)) if kernel.n_rods else 1.0
    batch = _Batch(x)
    everyone = np.arange(x.shape[0])
    use_newton = settings.polish and kernel.contact is None
    first_target = max(settings.newton_switch, settings.tol) if use_newton else settings.tol
    with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is caught and reported as "diverged"
        _relaxation(kernel, batch, everyone, slack_length, settings, first_target, scale)
        if use_newton:
            _polish_with_fallback(kernel, batch, slack_length, settings, scale)
    return _report(kernel, batch, actuation, slack_length, settings, Equilibrium)


def _polish_with_fallback(
    kernel: Kernel, batch: _Batch, slack_length: np.ndarray, settings: RelaxSettings, scale: float
) -> None:
    """Newton from the relaxed shapes. A shape Newton cannot finish relaxes ten times closer and
    tries again (twice); what still fails relaxes all the way to the tolerance."""
    target = max(settings.newton_switch, settings.tol)
    for attempt in range(3):
        ready = np.nonzero(batch.outcome == "ok")[0]
        if not ready.size:
            return
        x, solved, steps = newton.polish(kernel, batch.x[ready], slack_length[ready], settings.tol,
                                         settings.newton_steps)  # fmt: skip
        batch.x[ready[solved]] = x[solved]
        batch.iterations[ready] += steps
        batch.outcome[ready[solved]] = "done"
        unsolved = ready[~solved]
        if not unsolved.size:
            return
        batch.outcome[unsolved] = "cap"
        target = settings.tol if attempt == 2 else max(settings.tol, target / 10)
        _relaxation(kernel, batch, unsolved, slack_length, settings, target, scale)
        if target == settings.tol:
            return


def _report(
    kernel: Kernel,
    batch: _Batch,
    actuation: np.ndarray,
    slack_length: np.ndarray,
    settings: RelaxSettings,
    result_type: type,
) -> Equilibrium:
    structure = kernel.structure
    x = batch.x  # rods are exact: every stored shape was projected (start, each step, each Newton trial)
    state = cable_state(kernel, x, slack_length)
    axes = rod_axes(kernel, x)
    residual, compression = out_of_balance(kernel, node_forces(kernel, x, state), axes)
    worst = np.sqrt(_largest_square(residual))
    ends = x[:, : 2 * kernel.n_rods].reshape(x.shape[0], kernel.n_rods, 2, 3)
    rod_error = np.abs(np.linalg.norm(ends[:, :, 1] - ends[:, :, 0], axis=-1) - kernel.rod_lengths)
    stretch = (state.lengths - actuation) / kernel.springs - structure.rest_length
    taut = np.maximum(stretch, 0.0) * kernel.alive
    energy = 0.5 * (kernel.springs * structure.stiffness * taut**2).sum(axis=1)
    status = []
    slack = ~(state.tensions > 0).any(axis=1)
    for b in range(x.shape[0]):
        if batch.outcome[b] == "diverged":
            status.append("diverged")
        elif slack[b]:
            status.append("slack")
        elif worst[b] <= settings.tol * (1 + 1e-9):
            status.append("converged")
        else:
            status.append("cap")
    stiffness = np.zeros(x.shape[0])
    if settings.check_rigidity:
        candidates = np.nonzero([s == "converged" for s in status])[0]
        if candidates.size:
            lam = compression[candidates] / kernel.rod_lengths
            floor = rigidity.MECHANISM_FRACTION * float(kernel.keff.max())
            args = (kernel, x[candidates], slack_length[candidates], lam)
            if candidates.size <= EXACT_STIFFNESS_BATCH:
                stiffness[candidates] = rigidity.smallest_stiffness(*args)
                rigid = stiffness[candidates] >= floor
            else:
                rigid = rigidity.stiffer_than(*args, floor)
                stiffness[candidates] = floor
                if not rigid.all():
                    soft = candidates[~rigid]
                    stiffness[soft] = rigidity.smallest_stiffness(kernel, x[soft], slack_length[soft],
                                                                  compression[soft] / kernel.rod_lengths)
            for b in candidates[~rigid]:
                status[b] = "mechanism"
    return result_type(
        positions=x[:, kernel.inverse].copy(),
        cable_lengths=state.lengths,
        actuation=actuation,
        tensions=state.tensions,
        spring_stretch=stretch,
        rod_compression=compression,
        residual=worst,
        rod_length_error=rod_error.max(axis=1) if kernel.n_rods else np.zeros(x.shape[0]),
        iterations=batch.iterations,
        ke_resets=batch.resets,
        energy=energy,
        status=status,
        min_stiffness=stiffness,
    )
