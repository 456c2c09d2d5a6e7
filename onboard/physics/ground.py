"""Gravity and the ground, as a switch: equilibrium shapes resting on a base under their own weight.

The relaxation (`relax`) is the paper's model: no gravity, no ground. `settle` takes its shapes and
puts them on the ground under the node weights:

* **Weights**: m_i g on every node (robot-file masses, g = 9.81 m/s²), world z up, the ground the
  plane z = 0 (node centres on it).
* **The base**: the three nodes of the resting facet (the base triangle; of a quadrilateral base the
  hull facet that holds the centre-of-mass projection, `stability.resting`) are held on the plane,
  both ways: where the centre of mass is past an edge their reactions come out negative — the robot
  tips, and h ≤ 0 on that shape says so (for a triangle the off-edge node's reaction is W·h/d).
* **Other nodes** meet the ground one-sidedly: a node that would go below the plane is held on it,
  one that the ground would have to pull is released (active set) — the fourth node of a base
  quadrilateral lands when the sag brings it down.
* **Friction**: `slide` (the default) holds the contact nodes vertically only, they slide freely
  along the ground; `stick` holds them where they are (infinite friction). `slide` is what the
  dynamic world settles to: MuJoCo's soft friction creeps, its settled cable lengths do not depend
  on the friction coefficient (0 … 2), docs/results/gravity.md.

Solved by Newton's method on the full equilibrium (node coordinates and the rods' multipliers as
unknowns, the held coordinates eliminated, a halving line search) from the gravity-free shape placed
on its resting facet: a few steps, batched. Returns shapes in the world frame, the resting facet's
centroid above the origin. Units: m, N, kg. Imports numpy and the standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose, stability
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium, RelaxInputError
from tensegrity_roll.onboard.physics.mechanics import Kernel, cable_state, chunks, kernel_for, node_forces
from tensegrity_roll.onboard.physics.newton import constraint_jacobian, lagrangian_hessian

GRAVITY = 9.81  # m/s²
FRICTION = ("slide", "stick")
# Newton's damping (× the stiffest cable; it also regularises the rigid motions that sliding leaves
# free) and its growth after a step that no fraction could improve (Levenberg–Marquardt, as `newton`)
_DAMPING = (1e-9, 1e3)
_ROUNDS = 6  # active-set rounds at most
_DOWN = np.array([0.0, 0.0, -1.0])  # world z is up


@dataclass(frozen=True)
class Gravity:
    """The gravity-and-ground model (module docstring). SI units."""

    g: float = GRAVITY  # m/s²
    friction: str = "slide"  # slide | stick
    newton_steps: int = 200  # Newton steps at most per active-set round (near-mechanisms need ~150)

    def validated(self) -> Gravity:
        """Self, or RelaxInputError naming the bad setting."""
        if not (np.isfinite(self.g) and self.g >= 0):
            raise RelaxInputError(f"gravity must be a finite acceleration ≥ 0 m/s², got {self.g}")
        if self.friction not in FRICTION:
            raise RelaxInputError(f"friction must be one of {', '.join(FRICTION)}, got {self.friction!r}")
        return self


@dataclass
class Grounded:
    """Shapes on the ground. `equilibrium` has the world-frame positions (B, N, 3) m and the cable
    state under weight; `reactions` (B, N) N the ground's vertical force on each node (negative
    where a held base node would have to be pulled down: the robot tips); `contact` (B, N) bool the
    nodes on the ground; `facet` (B, 3) the resting facet's nodes."""

    equilibrium: Equilibrium
    reactions: np.ndarray
    contact: np.ndarray
    facet: np.ndarray


def weights(structure: Structure, g: float = GRAVITY, masses: np.ndarray | None = None) -> np.ndarray:
    """(N,) N: the node weights; RelaxInputError on a negative, NaN or infinite mass."""
    masses = structure.masses if masses is None else np.asarray(masses, dtype=float)
    if masses.shape != (structure.n_nodes,):
        raise RelaxInputError(f"expected {structure.n_nodes} node masses, got shape {masses.shape}")
    if not np.all(np.isfinite(masses)):
        raise RelaxInputError("node masses must be finite (found NaN or inf)")
    if np.any(masses < 0):
        raise RelaxInputError(f"node masses must not be negative (node {int(np.argmin(masses))}: {masses.min()} kg)")
    return masses * g


def resting_facet(structure: Structure, positions: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(facet nodes (B, 3), unit outward normal (B, 3) into the ground) of the facet each shape
    (B, N, 3) rests on when face base[b] is its base (`pose.face_down`'s rule, batched)."""
    table = stability.step_table(structure)
    nodes, down = np.zeros((positions.shape[0], 3), dtype=np.intp), np.zeros((positions.shape[0], 3))
    for face in np.unique(base):
        rows = np.flatnonzero(table.base == face)
        members = np.flatnonzero(base == face)
        shapes = positions[members]
        best = rows[np.argmax(stability.resting(structure, shapes, rows).margin, axis=1)]
        frame = stability.support(structure, shapes, best)
        pick = np.arange(members.size)
        down[members] = frame.down[pick, pick]
        other = np.where(frame.on_fourth[pick, pick], table.fourth[best], table.third[best])
        nodes[members] = np.stack([table.a[best], table.b[best], other], axis=1)
    return nodes, down


def place(structure: Structure, positions: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(world shapes (B, N, 3), facet nodes (B, 3)): each shape turned so that its resting facet of
    face base[b] lies on z = 0 with the body above, the facet's centroid over the origin."""
    nodes, down = resting_facet(structure, positions, base)
    turn = np.stack([pose.align(d, _DOWN) for d in down])  # (B, 3, 3): each facet normal onto −z
    world = np.einsum("bij,bnj->bni", turn, positions)
    centre = np.take_along_axis(world, nodes[..., None], axis=1).mean(axis=1, keepdims=True)
    return world - centre, nodes


def settle(
    structure: Structure,
    free: Equilibrium,
    base: int | np.ndarray,
    gravity: Gravity | None = None,
    *,
    broken: object = None,
    tol: float = 1e-6,
    masses: np.ndarray | None = None,
) -> Grounded:
    """The shapes of `free` (gravity-free equilibria, e.g. from `relax`) resting on face `base`
    (one index, or (B,)) under their weight; see the module docstring. `broken`: the cable indices
    `free` was relaxed with. `tol` N: largest out-of-balance force on a free coordinate. A shape
    whose Newton does not converge gets status `cap` with the reason; one that was not `converged`
    keeps its status."""
    gravity = (gravity or Gravity()).validated()
    if not (np.isfinite(tol) and tol > 0):
        raise RelaxInputError(f"tolerance must be a positive number of newtons, got {tol}")
    load = weights(structure, gravity.g, masses)
    bases = np.broadcast_to(np.asarray(base, dtype=np.intp), (free.batch,))
    if np.any((bases < 0) | (bases >= len(structure.faces))):
        raise RelaxInputError(f"base face index out of range 0..{len(structure.faces) - 1}")
    mask = np.zeros(structure.n_cables, dtype=bool)
    mask[list(broken or [])] = True
    kernel = kernel_for(structure, mask, False)
    world, facet = place(structure, free.positions, bases)
    x = np.ascontiguousarray(world[:, kernel.order])
    held = np.zeros(x.shape[:2], dtype=bool)
    held[np.arange(x.shape[0])[:, None], kernel.inverse[facet]] = True
    slack = free.actuation + kernel.rest
    lam = free.rod_compression / kernel.rod_lengths
    ext = np.zeros((kernel.n_nodes, 3))
    ext[:, 2] = -load[kernel.order]
    outs = [_settle_part(kernel, x[s], lam[s], slack[s], held[s], ext, gravity, tol)
            for s in chunks(x.shape[0], (3 * kernel.n_nodes + kernel.n_rods) ** 2)]  # fmt: skip
    x, lam, touching, reaction, worst, steps = (np.concatenate([o[k] for o in outs]) for k in range(6))
    return _grounded(structure, kernel, free, x, lam, touching, reaction, worst, steps, facet, tol)


def _settle_part(kernel: Kernel, x: np.ndarray, lam: np.ndarray, slack: np.ndarray, held: np.ndarray,
                 ext: np.ndarray, gravity: Gravity, tol: float) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Newton with the active set for one chunk of shapes (internal node order): rounds until no
    node of the converged shapes has to be released; returns x, λ, contact, reactions, residual, steps."""
    touching = held | (x[..., 2] < _touch(kernel))
    steps = np.zeros(x.shape[0], dtype=np.int64)
    for _ in range(_ROUNDS):
        x, lam, touching, worst, taken = _newton(kernel, x, lam, slack, touching, ext, gravity, tol)
        steps += taken
        reaction = -_forces(kernel, x, lam, slack, ext)[..., 2] * touching
        release = touching & ~held & (reaction < 0) & (worst <= tol)[:, None]
        if not release.any():
            break
        touching = touching & ~release
    return x, lam, touching, reaction, worst, steps


def _touch(kernel: Kernel) -> float:
    """m: a node this close to the plane is on it (1e-9 of the longest rod)."""
    return 1e-9 * float(kernel.rod_lengths.max())


def _forces(kernel: Kernel, x: np.ndarray, lam: np.ndarray, slack: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """(B, N, 3) N: cable, rod (λ ∇g) and external forces on the nodes."""
    forces = node_forces(kernel, x, cable_state(kernel, x, slack)) + ext
    two_r = 2 * kernel.n_rods
    axis = x[:, 1:two_r:2] - x[:, 0:two_r:2]
    push = lam[..., None] * axis
    forces[:, 0:two_r:2] -= push
    forces[:, 1:two_r:2] += push
    return forces


def _held_coordinates(touching: np.ndarray, friction: str) -> np.ndarray:
    """(B, 3N) bool: the coordinates the ground holds."""
    held = np.zeros((*touching.shape, 3), dtype=bool)
    held[..., 2] = touching
    if friction == "stick":
        held[..., :2] = touching[..., None]
    return held.reshape(touching.shape[0], -1)


def _measure(kernel: Kernel, x: np.ndarray, lam: np.ndarray, slack: np.ndarray, ext: np.ndarray,
             free: np.ndarray) -> tuple[np.ndarray, ...]:  # fmt: skip
    """(forces on the free coordinates (B, 3N) N, rod constraints g (B, R) m², largest residual (B,) N
    — a rod-length error counts as the stiffest cable pulling it —, merit (B,) N for the line search)."""
    forces = _forces(kernel, x, lam, slack, ext).reshape(free.shape) * free
    ends = x[:, : 2 * kernel.n_rods].reshape(x.shape[0], kernel.n_rods, 2, 3)
    axis = ends[:, :, 1] - ends[:, :, 0]
    g = 0.5 * (np.einsum("brk,brk->br", axis, axis) - kernel.rod_lengths**2)
    rods = float(kernel.keff.max()) * np.abs(g / kernel.rod_lengths)
    node = np.sqrt((forces.reshape(x.shape[0], -1, 3) ** 2).sum(axis=2).max(axis=1))
    worst = np.maximum(node, rods.max(axis=1, initial=0.0))
    return forces, g, worst, np.sqrt((forces**2).sum(axis=1)) + rods.sum(axis=1)


def _solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solutions of matrix (B, m, m) · δ = rhs (B, m); a zero step where a matrix is singular."""
    try:
        return np.linalg.solve(matrix, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.zeros(rhs.shape)
        for b in range(matrix.shape[0]):
            try:
                out[b] = np.linalg.solve(matrix[b], rhs[b])
            except np.linalg.LinAlgError:
                continue
        return out


def _restore(kernel: Kernel, x: np.ndarray, free: np.ndarray) -> np.ndarray:
    """x (B, N, 3) moved on its free coordinates by the least change that puts the rods back to
    their lengths to second order (one Gauss–Newton step on g = 0): lets full Newton steps through
    the line search, whose merit would count their second-order rod-length error."""
    jac = constraint_jacobian(kernel, x) * free[:, None, :]
    ends = x[:, : 2 * kernel.n_rods].reshape(x.shape[0], kernel.n_rods, 2, 3)
    axis = ends[:, :, 1] - ends[:, :, 0]
    g = 0.5 * (np.einsum("brk,brk->br", axis, axis) - kernel.rod_lengths**2)
    normal = jac @ jac.transpose(0, 2, 1)
    return x - (jac.transpose(0, 2, 1) @ _solve(normal, g)[..., None]).reshape(x.shape)


def _newton(kernel: Kernel, x: np.ndarray, lam: np.ndarray, slack: np.ndarray, touching: np.ndarray,
            ext: np.ndarray, gravity: Gravity, tol: float) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Newton on [H + εI, −Jᵀ; J, 0] [δx; δλ] = [F; −g] with the held coordinates fixed on z = 0
    (H the Hessian of the Lagrangian, J the rod constraints' Jacobian, F the node forces), the step
    cut where a free node would pass below the plane (it joins the contact set there) and halved
    until the merit falls; where no fraction does, the damping εI grows a thousandfold. Returns x,
    λ, contact, the largest free residual (B,) N, the steps (B,)."""
    x, lam, touching = x.copy(), lam.copy(), touching.copy()
    x[..., 2] = np.where(touching, 0.0, x[..., 2])
    n3, r = 3 * kernel.n_nodes, kernel.n_rods
    free = ~_held_coordinates(touching, gravity.friction)
    forces, g, worst, merit = _measure(kernel, x, lam, slack, ext, free)
    steps = np.zeros(x.shape[0], dtype=np.int64)
    diagonal = np.arange(n3)
    stiff = float(kernel.keff.max())
    damping = np.full(x.shape[0], _DAMPING[0] * stiff)
    for _ in range(gravity.newton_steps):
        work = np.flatnonzero((worst > tol) & (damping <= stiff))
        if not work.size:
            break
        xw, lw, fw, sw, tw = x[work], lam[work], free[work], slack[work], touching[work]
        matrix = np.zeros((work.size, n3 + r, n3 + r))
        matrix[:, :n3, :n3] = lagrangian_hessian(kernel, xw, sw, lw)
        matrix[:, diagonal, diagonal] += damping[work, None]
        jac = constraint_jacobian(kernel, xw)
        matrix[:, n3:, :n3] = jac
        matrix[:, :n3, n3:] = -jac.transpose(0, 2, 1)
        unknown = np.concatenate([fw, np.ones((work.size, r), dtype=bool)], axis=1)
        matrix *= unknown[:, :, None] & unknown[:, None, :]
        matrix[:, diagonal, diagonal] += ~fw
        delta = _solve(matrix, np.concatenate([forces[work], -g[work]], axis=1))
        dx, dl = delta[:, :n3].reshape(xw.shape), delta[:, n3:]
        falling = ~tw & (dx[..., 2] < 0)
        reach = np.where(falling, xw[..., 2] / np.where(falling, -dx[..., 2], 1.0), np.inf).min(axis=1)
        first = np.minimum(1.0, reach)
        pending = np.ones(work.size, dtype=bool)
        for fraction in (1.0, 0.5, 0.25, 0.125, 0.0625):
            rows = np.flatnonzero(pending)
            step = (fraction * first[rows])[:, None]
            trial_x = _restore(kernel, xw[rows] + step[..., None] * dx[rows], fw[rows])
            trial_t = tw[rows] | (trial_x[..., 2] < _touch(kernel))
            trial_x[..., 2] = np.where(trial_t, 0.0, trial_x[..., 2])
            trial_f = ~_held_coordinates(trial_t, gravity.friction)
            trial_l = lw[rows] + step * dl[rows]
            t_forces, t_g, t_worst, t_merit = _measure(kernel, trial_x, trial_l, sw[rows], ext, trial_f)
            joined = (trial_t != tw[rows]).any(axis=1)
            better = np.isfinite(t_merit) & ((t_merit < merit[work[rows]]) | joined)
            take = work[rows[better]]
            x[take], lam[take], touching[take], free[take] = (trial_x[better], trial_l[better], trial_t[better],
                                                             trial_f[better])  # fmt: skip
            forces[take], g[take] = t_forces[better], t_g[better]
            worst[take], merit[take] = t_worst[better], t_merit[better]
            pending[rows[better]] = False
            if not pending.any():
                break
        steps[work] += 1
        damping[work] = np.where(pending, damping[work] * _DAMPING[1],
                                 np.maximum(damping[work] / _DAMPING[1], _DAMPING[0] * stiff))  # fmt: skip
    return x, lam, touching, worst, steps


def _grounded(structure: Structure, kernel: Kernel, free: Equilibrium, x: np.ndarray, lam: np.ndarray,
              touching: np.ndarray, reaction: np.ndarray, worst: np.ndarray, steps: np.ndarray,
              facet: np.ndarray, tol: float) -> Grounded:  # fmt: skip
    """The result in structure node order, the cable state recomputed at the grounded shapes."""
    slack = free.actuation + kernel.rest
    state = cable_state(kernel, x, slack)
    stretch = (state.lengths - free.actuation) / kernel.springs - structure.rest_length
    taut = np.maximum(stretch, 0.0) * kernel.alive
    energy = 0.5 * (kernel.springs * structure.stiffness * taut**2).sum(axis=1)
    ends = x[:, : 2 * kernel.n_rods].reshape(x.shape[0], kernel.n_rods, 2, 3)
    rod_error = np.abs(np.linalg.norm(ends[:, :, 1] - ends[:, :, 0], axis=-1) - kernel.rod_lengths)
    solved = worst <= tol * (1 + 1e-9)
    status = [s if s != "converged" or ok else "cap" for s, ok in zip(free.status, solved, strict=True)]
    reason = [r if s != "cap" or ok else f"gravity: the grounded Newton stopped at {w:.1e} N"
              for r, s, ok, w in zip(free.reason or [""] * free.batch, status, solved, worst, strict=True)]  # fmt: skip
    equilibrium = replace(
        free, positions=x[:, kernel.inverse].copy(), cable_lengths=state.lengths, tensions=state.tensions,
        spring_stretch=stretch, rod_compression=lam * kernel.rod_lengths, residual=worst,
        rod_length_error=rod_error.max(axis=1, initial=0.0), iterations=free.iterations + steps, energy=energy,
        status=status, reason=reason,
    )  # fmt: skip
    return Grounded(equilibrium, reaction[:, kernel.inverse], touching[:, kernel.inverse], facet)


def best_step(
    structure: Structure,
    free: Equilibrium,
    choice: stability.StepChoice,
    gravity: Gravity | None,
    *,
    broken: object = None,
    tol: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray, Equilibrium]:
    """(B,) effective h of the best chosen step, (B,) its step-table row, and `free`.

    `stability.best_step` on `free` when `gravity` is None (the paper's model, at no cost). With
    `gravity`, the effective h is judged on the shapes each base of the chosen steps holds under
    their weight (`settle`, once per base; +inf where a shape does not settle), and the landing
    kind on the relaxed shapes: past the tipping point the held shape is not the shape the robot
    falls in (its overhang sags onto the ground while the base is held down)."""
    if gravity is None:
        h, rows = stability.best_step(structure, free.positions, choice)
        return h, rows, free
    table = stability.step_table(structure)
    lands = stability.landing_ok(structure, free.positions, choice)
    best_h, best_rows = np.full(free.batch, np.inf), np.full(free.batch, choice.rows[0])
    for face in np.unique(table.base[choice.rows]):
        columns = np.flatnonzero(table.base[choice.rows] == face)
        grounded = settle(structure, free, face, gravity, broken=broken, tol=tol).equilibrium
        h = stability.effective_heuristic(structure, grounded.positions, choice.rows[columns])
        h = np.where(lands[:, columns] & grounded.converged[:, None], h, np.inf)
        pick = h.argmin(axis=1)
        h = h[np.arange(free.batch), pick]
        better = h < best_h
        best_h, best_rows = np.where(better, h, best_h), np.where(better, choice.rows[columns][pick], best_rows)
    return best_h, best_rows, free
