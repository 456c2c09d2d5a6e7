"""The solver loops behind `onboard.relax`: kinetic-damping relaxation, polish, report.

Batched over the first axis; the relaxation iterates the active (unfinished) shapes only. Where a
shape stops (relaxation or Newton) its cable state, residual and rod compressions are kept, so
the report computes nothing twice. External node forces (N, 3) or (B, N, 3) N, in internal node
order, are added to the cable forces everywhere (relaxation, Newton, report); none by default.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.physics import newton, rigidity
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium, RelaxInputError, RelaxSettings
from tensegrity_roll.onboard.physics.mechanics import TINY, Evaluation, Kernel, chunks, dot3, evaluate, project_rods
from tensegrity_roll.onboard.physics.mechanics import dot as _dot

EXACT_STIFFNESS_BATCH = 8  # batches up to this size get the exact smallest stiffness …
EXACT_STIFFNESS_UNKNOWNS = 64  # … when the structure has at most this many rod coordinates
NEAR_MECHANISM = 1e-3  # a stalled shape whose softest mode is below this fraction of the stiffest cable
_DIVERGED_SIZE = 1e3  # a node farther than this many structure diameters from the start: diverged
_SQRT_HALF = float(np.sqrt(0.5))
_STALL_WINDOW = 32  # steps: past the stall guard's start, a residual that does not halve in this many stops
_DR_ENTRIES = 1 << 16  # (cables + nodes) × shapes per relaxation chunk: keeps the arrays in cache

_GATHER_NODES = 32  # from this many nodes the relaxation gathers cable ends by index (six/twelve-rod: products)
_EINSUM_BATCH = 4  # from this many shapes, the loop's sums over the middle axis are einsums (long inner loops)


def _middle_sum(count: int) -> Callable[..., np.ndarray]:
    """f(a, b, out): Σ a·b over the middle axis of (rows, k, B) arrays into out (rows, B) — the same sum
    either way: `dot` for a few shapes (least call cost), an einsum over the shapes for more."""
    if count < _EINSUM_BATCH:
        return lambda a, b, out: _dot(a, b, out=out, axis=1)
    return lambda a, b, out: np.einsum("rkb,rkb->rb", a, b, out=out)


@lru_cache(maxsize=128)
def _constants(kernel: Kernel, dtype: str) -> tuple[np.ndarray | None, ...]:
    """The kernel's arrays the relaxation loop uses, in its precision (cached per kernel), shaped
    for the node-major layout of `_Arrays`: k_eff (C, 1, 1), force map (N, C), incidence (C, N),
    rod incidence (R, N) (−1 at a rod's first end, +1 at its second) and its transpose,
    1/(√2 L) (R, 1, 1), L/2 (R, 1), and from `_GATHER_NODES` nodes on the cables' end nodes (2, C)
    (None below). Rod ends are gathered and scattered by matrix products, cable ends too in small
    structures; in large ones the incidence product is mostly zeros (a tenth of its cost by index,
    the same differences)."""
    kind = np.dtype(dtype)
    rods = np.zeros((kernel.n_rods, kernel.n_nodes))
    rods[np.arange(kernel.n_rods), 2 * np.arange(kernel.n_rods)] = -1.0
    rods[np.arange(kernel.n_rods), 2 * np.arange(kernel.n_rods) + 1] = 1.0
    return (kernel.keff.astype(kind)[:, None], kernel.force_map.astype(kind), kernel.incidence.astype(kind),
            rods.astype(kind), rods.T.astype(kind).copy(),
            (_SQRT_HALF / kernel.rod_lengths).astype(kind)[:, None, None],
            (0.5 * kernel.rod_lengths).astype(kind)[:, None],
            np.stack([kernel.ci, kernel.cj]) if kernel.n_nodes >= _GATHER_NODES else None)  # fmt: skip


def _nodal_mass(kernel: Kernel, density: np.ndarray, factor: float) -> np.ndarray:
    """(B,) factor × the largest nodal stiffness Σ (k_eff + T/L) for force densities (C, B) N/m."""
    per_cable = kernel.keff[:, None] + density
    nodal = kernel.abs_incidence.T @ per_cable
    if kernel.contact is not None:
        nodal = nodal + kernel.contact.stiffness_bound
    return factor * np.maximum(np.maximum.reduce(nodal, axis=0), TINY)


def _nodal_mass_one(kernel: Kernel, density: np.ndarray, factor: float) -> float:
    """`_nodal_mass` of one shape without rod contact, force densities (C,) N/m."""
    assert kernel.contact is None, "the one-shape loop runs without rod contact"
    nodal = kernel.abs_incidence.T @ (kernel.keff + density)
    return factor * max(float(nodal[nodal.argmax()]), TINY)


class _Batch:
    """Bookkeeping of the whole batch while active subsets are iterated."""

    def __init__(self, kernel: Kernel, x: np.ndarray) -> None:
        size = x.shape[0]
        self.x = x
        self.iterations = np.zeros(size, dtype=np.int64)
        self.resets = np.zeros(size, dtype=np.int64)
        self.outcome = np.full(size, "cap", dtype=object)
        self.reason = np.full(size, "iteration cap", dtype=object)
        self.evaluation = Evaluation.empty(size, kernel.incidence.shape[0], kernel.n_nodes, kernel.n_rods)
        self.fresh = np.zeros(size, dtype=bool)  # evaluation holds the state at x


class _Arrays:
    """The relaxation loop's arrays for the active shapes, node-major with the shape last: node
    arrays (N, 3, B), cable arrays (C, 3, B) and (C, B), rod arrays (R, 3, B) and (R, B),
    per-shape arrays (B,). Every gather and scatter over nodes is then one 2-d matrix product
    for the whole batch ((C, N) @ (N, 3B)), and per-shape factors broadcast without views.
    Finished shapes leave by copying the others (compaction), which also keeps every array
    contiguous."""

    STATE = ("x", "v", "rest", "ext", "kinetic", "mass", "step", "best", "budget", "active", "forces", "density",
             "live")

    def __init__(self, kernel: Kernel, x: np.ndarray, rest: np.ndarray, ext: np.ndarray | None,
                 budget: np.ndarray, active: np.ndarray) -> None:  # fmt: skip
        """`x`, `ext` (B, N, 3) and `rest` (B, C) in the batch's layout; the rest is allocated here."""
        count, dtype = x.shape[0], x.dtype
        self.x = np.ascontiguousarray(x.transpose(1, 2, 0))
        self.ext = None if ext is None else np.ascontiguousarray(ext.transpose(1, 2, 0))
        self.rest = np.ascontiguousarray(rest.T)
        self.v = np.zeros_like(self.x)
        self.kinetic, self.mass, self.best = np.zeros(count), np.zeros(count), np.full(count, np.inf)
        self.budget, self.active, self.live = budget, active, np.ones(count, dtype=bool)
        self.forces = np.empty_like(self.x)
        self.density = np.empty((rest.shape[1], count), dtype)
        self.step = np.zeros(count, dtype)
        self.count = count
        self._allocate(kernel.n_rods)

    def _allocate(self, n_rods: int) -> None:
        """The work buffers (no state) for `count` shapes."""
        count, dtype, n_cables = self.count, self.x.dtype, self.rest.shape[0]
        self.kick = np.empty_like(self.x)
        self.vec, self.pull = np.empty((n_cables, 3, count), dtype), np.empty((n_cables, 3, count), dtype)
        self.length = np.empty((n_cables, count), dtype)
        self.axes, self.push = np.empty((n_rods, 3, count), dtype), np.empty((n_rods, 3, count), dtype)
        self.compression, self.rod = np.empty((n_rods, count), dtype), np.empty((n_rods, count), dtype)
        self.square = np.empty((self.x.shape[0], count), dtype)
        self.worst, self.energy = np.empty(count), np.empty(count)
        self.going, self.peak = np.empty(count, dtype=bool), np.empty(count, dtype=bool)

    def keep(self, stay: np.ndarray, n_rods: int) -> None:
        """Compact: only the shapes marked in `stay` (count,) remain, in order."""
        for name in self.STATE:
            array = getattr(self, name)
            if array is not None:
                setattr(self, name, np.ascontiguousarray(array[..., stay]))
        self.count = int(stay.sum())
        self._allocate(n_rods)


class _Step:
    """The arithmetic both relaxation loops share, on buffers bound once: node arrays (N, 3[, B]),
    cable arrays (C, 3[, B]) and (C[, B]), rod arrays (R, 3[, B]) and (R[, B]) — one shape (2-d) or a
    batch, shape last (`_Arrays`) — and their 2-d views (rows, 3[B]) for the matrix products. The
    constants are `_constants`' (batch layout; `single` drops their shape axis); `middle(a, b, out)`
    sums a·b over the arrays' second axis (`dot` itself for one shape, `_middle_sum` for a batch)."""

    __slots__ = ("axes", "axes2", "cable_ends", "compression", "compression3", "density", "density3", "force_map",
                 "forces", "forces2", "half_rod", "incidence", "inv_rod", "keff", "kick2", "length", "middle", "pull",
                 "pull2", "push", "push2", "rest", "rod", "rod3", "rod_ends", "rod_sides", "square", "vec", "vec2",
                 "x", "x2")  # fmt: skip

    def __init__(self, constants: tuple[np.ndarray | None, ...], single: bool, middle: Callable[..., np.ndarray],
                 x: np.ndarray, rest: np.ndarray, vec: np.ndarray, pull: np.ndarray, forces: np.ndarray,
                 axes: np.ndarray, push: np.ndarray, kick: np.ndarray, length: np.ndarray, density: np.ndarray,
                 compression: np.ndarray, rod: np.ndarray, square: np.ndarray) -> None:  # fmt: skip
        keff, self.force_map, self.incidence, self.rod_ends, self.rod_sides, inv_rod, half_rod, self.cable_ends = \
            constants  # fmt: skip
        self.keff, self.inv_rod, self.half_rod = (keff[:, 0], inv_rod[:, :, 0], half_rod[:, 0]) if single else \
            (keff, inv_rod, half_rod)  # fmt: skip
        self.x, self.rest, self.vec, self.pull, self.forces = x, rest, vec, pull, forces
        self.axes, self.push = axes, push
        self.x2, self.vec2, self.pull2, self.forces2, self.axes2, self.push2, self.kick2 = (
            a.reshape(a.shape[0], -1) for a in (x, vec, pull, forces, axes, push, kick))  # fmt: skip
        self.length, self.density, self.compression, self.rod, self.square = length, density, compression, rod, square
        self.density3, self.compression3, self.rod3 = density[:, None], compression[:, None], rod[:, None]
        self.middle = middle

    def cable_forces(self) -> None:
        """Cable lengths, force densities T/L (N/m, tension only) and the node forces at x."""
        if self.cable_ends is None:
            np.dot(self.incidence, self.x2, out=self.vec2)
        else:
            np.subtract(self.x.take(self.cable_ends[1], axis=0), self.x.take(self.cable_ends[0], axis=0), out=self.vec)
        self.middle(self.vec, self.vec, self.length)
        length, density = self.length, self.density
        np.sqrt(length, out=length)
        np.subtract(length, self.rest, out=density)
        np.maximum(density, 0.0, out=density)
        density *= self.keff
        density /= length
        np.multiply(self.vec, self.density3, out=self.pull)
        np.dot(self.force_map, self.pull2, out=self.forces2)

    def rod_free(self) -> None:
        """Remove the rod-axial part of the node forces (the rods' constraint force; rods are exact, so
        their unit axes are the end differences over the lengths); then each node's |f|² into square."""
        axes, push, forces2 = self.axes, self.push, self.forces2
        np.dot(self.rod_ends, self.x2, out=self.axes2)  # second end − first end
        axes *= self.inv_rod  # unit axes / √2
        np.dot(self.rod_ends, forces2, out=self.push2)
        self.middle(push, axes, self.compression)  # −(f_a − f_b)·e/√2
        np.multiply(axes, self.compression3, out=push)
        forces2 -= np.dot(self.rod_sides, self.push2, out=self.kick2)  # f_a −= μe, f_b += μe: the best compression μ
        self.middle(self.forces, self.forces, self.square)

    def project(self) -> None:
        """Move both ends of every rod along it so that it has exactly its length."""
        axes, rod = self.axes, self.rod
        np.dot(self.rod_ends, self.x2, out=self.axes2)
        self.middle(axes, axes, rod)
        np.sqrt(rod, out=rod)
        np.divide(self.half_rod, rod, out=rod)
        np.subtract(0.5, rod, out=rod)
        axes *= self.rod3
        self.x2 -= np.dot(self.rod_sides, self.axes2, out=self.kick2)


def _relaxation(
    kernel: Kernel,
    batch: _Batch,
    members: np.ndarray,
    slack_length: np.ndarray,
    settings: RelaxSettings,
    target: float,
    scale: float,
    external: np.ndarray | None,
) -> None:
    """Kinetic-damping relaxation of `members` until their residual is at most `target` N.

    Finished members get outcome "ok" (target reached), "diverged" or stay "cap" (with the
    reason: stalled or the iteration cap); every member but a diverged one leaves its evaluation.
    The loop body is about thirty numpy calls on buffers allocated once (`_Arrays`, node-major):
    rods are exact after every projection, so their unit axes are the end differences over the
    rod lengths; rod ends are gathered and scattered by 2-d matrix products; divergence and
    stalling are checked every 32 steps.
    """
    if members.size == 1 and kernel.contact is None:
        _relax_one(kernel, batch, int(members[0]), slack_length, settings, target, scale, external)
        return
    dtype = np.dtype(settings.dtype)
    constants = _constants(kernel, settings.dtype)
    a = _Arrays(kernel, batch.x[members].astype(dtype), slack_length[members].astype(dtype),
                None if external is None else external[members].astype(dtype),
                settings.max_iterations - batch.iterations[members], members.copy())  # fmt: skip
    multiply, dot = np.multiply, _dot
    target_sq = target * target
    limit_sq = (_DIVERGED_SIZE * scale) ** 2 * a.x.shape[0]
    first_budget = int(a.budget.min()) if a.count else 0
    contact, two_r = kernel.contact, 2 * kernel.n_rods
    steps, rebind = 0, True
    while a.count:
        if rebind:  # drop the finished members, then bind the current arrays and views to locals
            if not a.live.all():
                a.keep(a.live.copy(), kernel.n_rods)
            x, v, ext, density, forces, kick, square, worst, going, energy, peak, kinetic, step = (
                a.x, a.v, a.ext, a.density, a.forces, a.kick, a.square, a.worst, a.going, a.energy, a.peak, a.kinetic,
                a.step)  # fmt: skip
            count, rebind = a.count, False
            single, v_flat, x_flat = count == 1, v.reshape(-1, count), x.reshape(-1, count)
            s = _Step(constants, False, _middle_sum(count), x, a.rest, a.vec, a.pull, forces, a.axes, a.push, kick,
                      a.length, density, a.compression, a.rod, square)  # fmt: skip
        s.cable_forces()
        if ext is not None:
            forces += ext
        if contact is not None:
            forces[:two_r] += contact.forces(x[:two_r].transpose(2, 0, 1)).transpose(1, 2, 0)
        if steps == 0:
            a.mass[:] = _nodal_mass(kernel, density, settings.mass_factor)
            step[:] = 0.5 / a.mass
        s.rod_free()
        np.maximum.reduce(square, axis=0, out=worst)
        np.greater(worst, target_sq, out=going)  # NaN stops too, sorted out below
        stalled = None
        if steps % _STALL_WINDOW == _STALL_WINDOW - 1:
            blown = ~(dot(x_flat, x_flat, axis=0) < limit_sq)
            stalled = ~(worst < 0.5 * a.best) & (batch.iterations[a.active] + steps > settings.stall_iterations)
            np.copyto(a.best, worst, where=worst < 0.5 * a.best)
            going &= ~(blown | stalled)
            worst[blown] = np.nan
        if steps >= first_budget:
            going &= steps < a.budget
        if not (going[0] if single else going.all()):  # members stop now (recorded, frozen till a compaction)
            newly = a.live & ~going
            if newly.any():
                _finish(batch, a, newly, steps, target_sq, stalled)
            live = int(a.live.sum())
            if not live:
                return
            rebind = 4 * live <= 3 * count
        multiply(forces, step, out=kick)
        v += kick
        dot(v_flat, v_flat, out=energy, axis=0)
        np.less(energy, kinetic, out=peak)
        hit = peak[0] if single else peak.any()
        if hit and (single or peak.all()):  # every shape peaked (always so for one shape): whole arrays
            batch.resets[a.active] += 1
            a.mass[:] = _nodal_mass(kernel, density, settings.mass_factor)
            np.divide(0.5, a.mass, out=step)
            multiply(forces, step, out=v)  # Eq. 5
            dot(v_flat, v_flat, out=energy, axis=0)
            np.divide(1.0, a.mass, out=step)
        elif hit:
            hit = np.flatnonzero(peak)
            batch.resets[a.active[hit]] += 1
            a.mass[hit] = _nodal_mass(kernel, density.take(hit, axis=1), settings.mass_factor)
            restart = (0.5 / a.mass[hit]) * forces.take(hit, axis=2)  # Eq. 5
            v[..., hit] = restart
            restart = restart.reshape(-1, hit.size)
            energy[hit] = dot(restart, restart, axis=0)
            np.divide(a.live, a.mass, out=step)  # frozen members keep a zero step
        elif steps == 0:
            np.divide(a.live, a.mass, out=step)
        kinetic[:] = energy
        x += v
        s.project()
        steps += 1


def _relax_one(kernel: Kernel, batch: _Batch, member: int, slack_length: np.ndarray, settings: RelaxSettings,
               target: float, scale: float, external: np.ndarray | None) -> None:  # fmt: skip
    """`_relaxation` of one shape without rod contact: the same steps and the same arithmetic on
    (N, 3) arrays, the shape's scalars (residual, kinetic energy, step) kept as Python floats — no
    per-shape arrays, masks or compaction, a fifth fewer numpy calls per step (one shape's time is
    all call overhead)."""
    dtype = np.dtype(settings.dtype)
    x = batch.x[member].astype(dtype)
    rest = slack_length[member].astype(dtype)
    ext = None if external is None else external[member].astype(dtype)
    n_cables, n_rods, n_nodes = rest.size, kernel.n_rods, x.shape[0]
    v, forces, kick = np.zeros_like(x), np.empty_like(x), np.empty_like(x)
    length, density = np.empty(n_cables, dtype), np.empty(n_cables, dtype)
    s = _Step(_constants(kernel, settings.dtype), True, _dot, x, rest, np.empty((n_cables, 3), dtype),
              np.empty((n_cables, 3), dtype), forces, np.empty((n_rods, 3), dtype), np.empty((n_rods, 3), dtype), kick,
              length, density, np.empty(n_rods, dtype), np.empty(n_rods, dtype), np.empty(n_nodes, dtype))  # fmt: skip
    square, compression, v_flat, x_flat = s.square, s.compression, v.reshape(-1), x.reshape(-1)
    multiply, dot = np.multiply, _dot
    target_sq, limit_sq = target * target, (_DIVERGED_SIZE * scale) ** 2 * n_nodes
    budget = settings.max_iterations - int(batch.iterations[member])
    before = int(batch.iterations[member])
    kinetic, best, stalled, steps = 0.0, np.inf, False, 0
    while True:
        s.cable_forces()
        if ext is not None:
            forces += ext
        if steps == 0:
            mass = _nodal_mass_one(kernel, density, settings.mass_factor)
            step = 0.5 / mass
        s.rod_free()
        worst = float(square[square.argmax()])  # argmax: a tenth of max's cost on small arrays; NaN first too
        going = worst > target_sq  # NaN stops too
        if steps % _STALL_WINDOW == _STALL_WINDOW - 1:
            blown = not dot(x_flat, x_flat) < limit_sq
            improved = worst < 0.5 * best
            stalled = not improved and before + steps > settings.stall_iterations
            best = worst if improved else best
            going = going and not (blown or stalled)
            worst = np.nan if blown else worst
        if not going or steps >= budget:
            break
        multiply(forces, step, out=kick)
        v += kick
        energy = float(dot(v_flat, v_flat))
        if energy < kinetic:  # the kinetic energy peaked: restart from rest (Eq. 5)
            batch.resets[member] += 1
            mass = _nodal_mass_one(kernel, density, settings.mass_factor)
            multiply(forces, 0.5 / mass, out=v)
            energy = float(dot(v_flat, v_flat))
            step = 1.0 / mass
        elif steps == 0:
            step = 1.0 / mass
        kinetic = energy
        x += v
        s.project()
        steps += 1
    _record(batch, np.array([member]), steps, np.array([worst]), target_sq, np.array([stalled]),
            (x[None], length[None], density[None], forces[None], compression[None]))  # fmt: skip


def _finish(batch: _Batch, a: _Arrays, newly: np.ndarray, steps: int, target_sq: float,
            stalled: np.ndarray | None) -> None:  # fmt: skip
    """Record the members that stop at this step (`newly`) and freeze them (zero velocity and
    step) until the next compaction drops them. When every shape of the arrays stops (always so for
    one shape) the arrays are read whole, without gathers."""
    rows = np.flatnonzero(newly)
    arrays = (a.x, a.length, a.density, a.forces, a.compression)
    if rows.size < a.count:
        arrays = tuple(array.take(rows, axis=-1) for array in arrays)
    _record(batch, a.active[rows], steps, a.worst[rows], target_sq, None if stalled is None else stalled[rows],
            tuple(np.moveaxis(array, -1, 0) for array in arrays))  # fmt: skip
    a.live &= ~newly
    if a.live.any():
        a.v[..., newly] = 0.0
        a.step[newly] = 0.0
        a.kinetic[newly] = 0.0


def _record(batch: _Batch, members: np.ndarray, steps: int, worst: np.ndarray, target_sq: float,
            stalled: np.ndarray | None, state: tuple[np.ndarray, ...]) -> None:  # fmt: skip
    """Record in `batch` the members (K,) whose relaxation stops after `steps` steps, with their
    squared worst residual `worst` (K,) N² (NaN or inf: diverged), which of them stalled (K,) bool or
    None, and their `state`: positions (K, N, 3) m, cable lengths (K, C) m, force densities (K, C)
    N/m, node forces (K, N, 3) N and the loop's rod values −√2 × compression (K, R) N. A diverged
    member keeps its last stored shape (never a NaN)."""
    batch.iterations[members] += steps
    batch.outcome[members[worst <= target_sq]] = "ok"
    if stalled is not None:
        batch.reason[members[stalled]] = f"stalled: the residual did not halve in {_STALL_WINDOW} steps"
    finite = np.isfinite(worst)
    if not finite.all():
        batch.outcome[members[~finite]] = "diverged"
        members, worst, state = members[finite], worst[finite], tuple(array[finite] for array in state)
    x, length, density, forces, compression = state
    batch.x[members] = x
    evaluation = batch.evaluation
    evaluation.lengths[members] = length
    evaluation.tensions[members] = density * length
    evaluation.residual[members] = forces
    evaluation.compression[members] = -_SQRT_HALF * compression  # the loop keeps −√2 × compression
    evaluation.worst[members] = np.sqrt(worst)
    batch.fresh[members] = x.dtype == np.float64  # float32 states are evaluated again in float64


def _rod_lengths(kernel: Kernel, x: np.ndarray) -> np.ndarray:
    """(B, R) m: the distance between the two ends of every rod of the shapes x (B, N, 3)."""
    two_r = 2 * kernel.n_rods
    axis = x[:, 1:two_r:2] - x[:, 0:two_r:2]
    return np.sqrt(dot3(axis, axis))


def solve(
    kernel: Kernel,
    actuation: np.ndarray,
    positions: np.ndarray,
    settings: RelaxSettings,
    external: np.ndarray | None = None,
) -> Equilibrium:
    """Relax every shape of the batch; see `onboard.relax.relax`. `positions` (B, N, 3) and
    `external` ((N, 3) or (B, N, 3) N, or None) are in the structure's node order."""
    x = np.ascontiguousarray(positions.take(kernel.order, axis=1), dtype=float)
    if (_rod_lengths(kernel, x) < 1e-12).any():
        raise RelaxInputError("start shape has a rod whose two end nodes coincide")
    if external is not None:
        external = np.ascontiguousarray(np.broadcast_to(external, x.shape).take(kernel.order, axis=1), dtype=float)
    project_rods(kernel, x)
    slack_length = actuation + kernel.rest
    scale = float(kernel.rod_lengths.max()) if kernel.n_rods else 1.0
    batch = _Batch(kernel, x)
    use_newton = settings.polish and kernel.contact is None
    switch = settings.newton_switch
    first_target = max(switch, settings.tol) if use_newton else settings.tol
    chunk = max(1, _DR_ENTRIES // (kernel.incidence.shape[0] + kernel.n_nodes))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # blow-ups are reported "diverged"
        for part in range(0, x.shape[0], chunk):
            members = np.arange(part, min(part + chunk, x.shape[0]))
            _relaxation(kernel, batch, members, slack_length, settings, first_target, scale, external)
        if use_newton:
            _polish_with_fallback(kernel, batch, slack_length, settings, scale, switch, external)
    return _report(kernel, batch, actuation, slack_length, settings, external)


def _polish_with_fallback(
    kernel: Kernel,
    batch: _Batch,
    slack_length: np.ndarray,
    settings: RelaxSettings,
    scale: float,
    switch: float,
    external: np.ndarray | None,
) -> None:
    """Newton from the relaxed shapes. A shape Newton cannot finish relaxes ten times closer and
    tries again (twice); what still fails relaxes all the way to the tolerance, and where that
    stalls (very soft equilibria converge slowly) Newton gets a last try from the stalled shape."""
    target = max(switch, settings.tol)
    for attempt in range(4):
        if attempt < 3:
            ready = np.nonzero(batch.outcome == "ok")[0]
        else:
            ready = np.nonzero((batch.outcome == "cap") & batch.fresh & (batch.evaluation.worst < switch))[0]
        if attempt == 0:  # relaxed to the tolerance already (e.g. started at the equilibrium): nothing to polish
            finished = batch.fresh[ready] & (batch.evaluation.worst[ready] <= settings.tol)
            batch.outcome[ready[finished]] = "done"
            ready = ready[~finished]
        if not ready.size:
            return
        whole = ready.size == batch.x.shape[0]  # every shape (in order): the batch's arrays, no gathers
        rows = slice(None) if whole else ready
        known = (batch.evaluation if whole else batch.evaluation.take(ready)) if batch.fresh[rows].all() else None
        x, solved, steps, evaluation = newton.polish(
            kernel, batch.x[rows], slack_length[rows], settings.tol, settings.newton_steps,
            None if external is None else external[rows], known)  # fmt: skip
        if whole:
            batch.x, batch.evaluation = x, evaluation
        else:
            batch.x[ready] = x
            batch.evaluation.put(ready, evaluation)
        batch.fresh[ready] = True
        batch.iterations[ready] += steps
        batch.outcome[ready[solved]] = "done"
        unsolved = ready[~solved]
        if not unsolved.size or attempt == 3:
            return
        batch.outcome[unsolved] = "cap"
        target = settings.tol if attempt == 2 else max(settings.tol, target / 10)
        _relaxation(kernel, batch, unsolved, slack_length, settings, target, scale, external)


def _rigidity(kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, compression: np.ndarray) -> tuple[
        np.ndarray, np.ndarray]:  # fmt: skip
    """(rigid (B,) bool, smallest stiffness (B,) N/m) of converged shapes: exact eigenvalues for
    small batches of small structures and for every mechanism, else a Cholesky test against the
    floor, whose rigid shapes report the floor as their certified lower bound."""
    floor = rigidity.MECHANISM_FRACTION * float(kernel.keff.max())
    lam = compression / kernel.rod_lengths
    size = 5 * (kernel.n_nodes - kernel.n_rods)  # rod coordinates: 5 per rod and per free node
    exact = x.shape[0] <= EXACT_STIFFNESS_BATCH and size <= EXACT_STIFFNESS_UNKNOWNS
    rigid = np.zeros(x.shape[0], dtype=bool)
    stiffness = np.full(x.shape[0], floor)
    for part in chunks(x.shape[0], size * size):
        matrix = rigidity.stiffness_matrix(kernel, x[part], slack_length[part], lam[part])
        if exact:
            stiffness[part] = np.linalg.eigvalsh(matrix)[:, 0]
            rigid[part] = stiffness[part] >= floor
            continue
        matrix[:, np.arange(size), np.arange(size)] -= floor
        rigid[part] = ok = rigidity.positive_definite(matrix)
        if not ok.all():
            stiffness[part][~ok] = np.linalg.eigvalsh(matrix[~ok])[:, 0] + floor
    return rigid, stiffness


def _report(
    kernel: Kernel,
    batch: _Batch,
    actuation: np.ndarray,
    slack_length: np.ndarray,
    settings: RelaxSettings,
    external: np.ndarray | None,
) -> Equilibrium:
    structure = kernel.structure
    x = batch.x  # rods are exact: every stored shape was projected (start, each step, each Newton trial)
    stale = (~batch.fresh).nonzero()[0]
    if stale.size:
        batch.evaluation.put(stale, evaluate(kernel, x[stale], slack_length[stale],
                                             None if external is None else external[stale]))  # fmt: skip
    state = batch.evaluation
    rod_error = np.abs(_rod_lengths(kernel, x) - kernel.rod_lengths)
    stretch = (state.lengths - actuation) / kernel.springs - structure.rest_length
    taut = np.maximum(stretch, 0.0) * kernel.alive
    energy = 0.5 * (kernel.springs * structure.stiffness * taut**2).sum(axis=1)
    slack = ~(state.tensions > 0).any(axis=1)
    diverged = batch.outcome == "diverged"
    converged = ~diverged & ~slack & (state.worst <= settings.tol * (1 + 1e-9))
    status = np.full(x.shape[0], "cap", dtype=object)
    status[converged] = "converged"
    status[slack] = "slack"
    status[diverged] = "diverged"
    stiffness = np.zeros(x.shape[0])
    candidates = converged.nonzero()[0]
    if settings.check_rigidity and candidates.size:
        rigid, stiffness[candidates] = _rigidity(kernel, x[candidates], slack_length[candidates],
                                                 state.compression[candidates])  # fmt: skip
        status[candidates[~rigid]] = "mechanism"
    cap = status == "cap"
    reason = np.where(cap, batch.reason, "")
    soft = (cap & (batch.reason != "iteration cap") & (state.worst < settings.newton_switch)).nonzero()[0]
    if soft.size and kernel.n_rods:
        stiffness[soft] = rigidity.smallest_stiffness(kernel, x[soft], slack_length[soft],
                                                      state.compression[soft] / kernel.rod_lengths)  # fmt: skip
        relative = stiffness[soft] / float(kernel.keff.max())
        for b, fraction in zip(soft, relative, strict=True):
            if fraction < NEAR_MECHANISM:
                reason[b] = (f"stalled at {state.worst[b]:.1e} N on a mode of {stiffness[b]:.1e} N/m ({fraction:.0e} "
                             "of the stiffest cable): a near-mechanism, too soft to converge")  # fmt: skip
    return Equilibrium(
        positions=x.take(kernel.inverse, axis=1),
        cable_lengths=state.lengths,
        actuation=actuation,
        tensions=state.tensions,
        spring_stretch=stretch,
        rod_compression=state.compression,
        residual=state.worst,
        rod_length_error=np.maximum.reduce(rod_error, axis=1) if kernel.n_rods else np.zeros(x.shape[0]),
        iterations=batch.iterations,
        ke_resets=batch.resets,
        energy=energy,
        status=status.tolist(),
        min_stiffness=stiffness,
        reason=reason.tolist(),
    )
