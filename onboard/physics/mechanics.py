"""Mechanics primitives shared by the relaxation, the Newton polish and the rigidity check.

`Kernel` holds the per-structure constants in internal node order: rod r joins nodes (2r, 2r+1)
and nodes on no rod come last; `Kernel.order` maps internal to structure order. Every function is
batched over the first axis. Units: m, N.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import contact as rod_contact

if hasattr(np, "vecdot"):  # numpy ≥ 2: a ufunc, a third of einsum's call cost on small arrays
    dot = np.vecdot
else:  # pragma: no cover - numpy 1.x

    def dot(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None, axis: int = -1) -> np.ndarray:
        """Σ a·b over `axis` (numpy 1.x stand-in for np.vecdot)."""
        return np.multiply(a, b).sum(axis=axis, out=out)


_DOT3_ROWS = 512  # from this many 3-vectors, `dot3` sums three whole-array products (faster than dot's per-row loop)


def dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Σ a·b over a last axis of length 3, a and b of one shape: `dot` for a few vectors (least call cost),
    three products over the whole arrays for many — the same sum in the same order, so the same bits."""
    if a.size < 3 * _DOT3_ROWS:
        return dot(a, b)
    out = a[..., 0] * b[..., 0]
    out += a[..., 1] * b[..., 1]
    out += a[..., 2] * b[..., 2]
    return out


TINY = float(np.finfo(float).tiny)


@dataclass(frozen=True, eq=False)
class Kernel:
    """Per-structure constants for the solver, in internal node order."""

    structure: Structure
    order: np.ndarray  # (N,) internal -> structure node index
    inverse: np.ndarray  # (N,) structure -> internal node index
    n_rods: int
    rod_lengths: np.ndarray  # (R,) m
    ci: np.ndarray  # (C,) internal start node of each cable
    cj: np.ndarray  # (C,) internal end node
    incidence: np.ndarray  # (C, N): -1 at ci, +1 at cj
    force_map: np.ndarray  # (N, C): node forces = force_map @ (force density * cable vector)
    abs_incidence: np.ndarray  # (C, N)
    keff: np.ndarray  # (C,) N/m, zero for broken cables
    alive: np.ndarray  # (C,) bool, not broken
    springs: np.ndarray  # (C,) n
    rest: np.ndarray  # (C,) m, n * l0 (the actuator length is added per shape)
    contact: rod_contact.ContactModel | None

    @property
    def n_nodes(self) -> int:
        return int(self.order.shape[0])


def kernel_for(structure: Structure, broken: np.ndarray, contact: bool) -> Kernel:
    """The (cached) kernel for a structure, a broken-cable mask and the contact switch."""
    return _kernel(structure, tuple(np.asarray(broken, dtype=bool).tolist()), bool(contact))


@lru_cache(maxsize=64)
def _kernel(structure: Structure, broken: tuple[bool, ...], contact: bool) -> Kernel:
    rod_nodes = structure.rods.reshape(-1)
    free = np.setdiff1d(np.arange(structure.n_nodes), rod_nodes)
    order = np.concatenate([rod_nodes, free]).astype(np.intp)
    inverse = np.empty_like(order)
    inverse[order] = np.arange(order.size)
    ci, cj = inverse[structure.cables[:, 0]], inverse[structure.cables[:, 1]]
    incidence = np.zeros((structure.n_cables, structure.n_nodes))
    incidence[np.arange(structure.n_cables), ci] = -1.0
    incidence[np.arange(structure.n_cables), cj] = 1.0
    alive = ~np.array(broken, dtype=bool)
    model = None
    if contact and structure.rod_diameter > 0:
        model = rod_contact.ContactModel.for_rods(structure.n_rods, structure.rod_diameter)
    return Kernel(
        structure=structure,
        order=order,
        inverse=inverse,
        n_rods=structure.n_rods,
        rod_lengths=structure.rod_lengths.copy(),
        ci=ci,
        cj=cj,
        incidence=incidence,
        force_map=-incidence.T.copy(),
        abs_incidence=np.abs(incidence),
        keff=np.where(alive, structure.effective_stiffness, 0.0),
        alive=alive,
        springs=structure.springs_per_cable.copy(),
        rest=structure.springs_per_cable * structure.rest_length,
        contact=model,
    )


def chunks(batch: int, entries_per_shape: int, budget: int = 2_000_000) -> list[slice]:
    """Consecutive slices of a batch whose shapes hold at most `budget` matrix entries together
    (16 MB of float64 by default; one shape per slice at least)."""
    size = max(1, budget // max(1, entries_per_shape))
    return [slice(k, k + size) for k in range(0, batch, size)]


@dataclass
class CableState:
    """Cable quantities of a batch of shapes. Shapes (B, C, 3) and (B, C)."""

    vectors: np.ndarray  # from ci to cj, m
    lengths: np.ndarray  # m
    tensions: np.ndarray  # N
    density: np.ndarray  # N/m, tension / length


def cable_state(kernel: Kernel, x: np.ndarray, slack_length: np.ndarray) -> CableState:
    """Cable vectors, lengths and tensions for positions x (B, N, 3) and slack lengths (B, C)."""
    vectors = x.take(kernel.cj, axis=1) - x.take(kernel.ci, axis=1)  # take: a third of fancy indexing's cost
    lengths = np.sqrt(dot3(vectors, vectors))
    tensions = np.maximum(lengths - slack_length, 0.0)
    tensions *= kernel.keff
    density = tensions / np.maximum(lengths, TINY)
    return CableState(vectors, lengths, tensions, density)


def node_forces(kernel: Kernel, x: np.ndarray, state: CableState) -> np.ndarray:
    """(B, N, 3) N: cable forces on the nodes, plus rod contact when it is modelled."""
    forces = np.matmul(kernel.force_map, state.density[..., None] * state.vectors)
    if kernel.contact is not None:
        forces += kernel.contact.forces(x[:, : 2 * kernel.n_rods])
    return forces


def rod_axes(kernel: Kernel, x: np.ndarray) -> np.ndarray:
    """(B, R, 3): unit vectors from the first to the second end of each rod."""
    ends = x[:, : 2 * kernel.n_rods].reshape(x.shape[0], kernel.n_rods, 2, 3)
    axis = ends[:, :, 1] - ends[:, :, 0]
    return axis / np.linalg.norm(axis, axis=-1, keepdims=True)


def out_of_balance(kernel: Kernel, forces: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forces left after the best rod compressions, and those compressions.

    Returns the residual forces (B, N, 3) N and the rod compressions (B, R) N (positive pushes
    the rod ends apart): the least-squares rod force for each rod's pair of node forces.
    """
    residual = forces.copy()
    rods = residual[:, : 2 * kernel.n_rods].reshape(forces.shape[0], kernel.n_rods, 2, 3)
    compression = 0.5 * np.einsum("brk,brk->br", rods[:, :, 0] - rods[:, :, 1], axes)
    push = compression[..., None] * axes
    rods[:, :, 0] -= push
    rods[:, :, 1] += push
    return residual, compression


@dataclass
class Evaluation:
    """Everything the report needs at a batch of shapes, computed once where the solver stops.

    Shapes (B, C), (B, N, 3), (B, R), (B,) in internal node order."""

    lengths: np.ndarray  # (B, C) m
    tensions: np.ndarray  # (B, C) N
    residual: np.ndarray  # (B, N, 3) N, node forces left after the best rod compressions
    compression: np.ndarray  # (B, R) N, positive pushes the rod ends apart
    worst: np.ndarray  # (B,) N, largest node residual

    @classmethod
    def empty(cls, batch: int, n_cables: int, n_nodes: int, n_rods: int) -> Evaluation:
        return cls(np.zeros((batch, n_cables)), np.zeros((batch, n_cables)), np.zeros((batch, n_nodes, 3)),
                   np.zeros((batch, n_rods)), np.zeros(batch))  # fmt: skip

    @classmethod
    def joined(cls, parts: list[Evaluation]) -> Evaluation:
        """The evaluations of consecutive sub-batches as one."""
        return cls(*(np.concatenate([vars(p)[name] for p in parts]) for name in vars(parts[0])))

    def take(self, index: np.ndarray) -> Evaluation:
        return Evaluation(self.lengths[index], self.tensions[index], self.residual[index],
                          self.compression[index], self.worst[index])  # fmt: skip

    def put(self, index: np.ndarray, other: Evaluation, rows: np.ndarray | slice = slice(None)) -> None:
        """Store `other`'s `rows` at `index`."""
        self.lengths[index] = other.lengths[rows]
        self.tensions[index] = other.tensions[rows]
        self.residual[index] = other.residual[rows]
        self.compression[index] = other.compression[rows]
        self.worst[index] = other.worst[rows]


def evaluate(
    kernel: Kernel, x: np.ndarray, slack_length: np.ndarray, external: np.ndarray | None = None
) -> Evaluation:
    """Cable state, residual forces and rod compressions at shapes x (B, N, 3) with exact rods.

    `external`: forces on the nodes (N, 3) or (B, N, 3) N, added to the cable forces."""
    state = cable_state(kernel, x, slack_length)
    forces = node_forces(kernel, x, state)
    if external is not None:
        forces += external
    two_r = 2 * kernel.n_rods
    axes = (x[:, 1:two_r:2] - x[:, 0:two_r:2]) / kernel.rod_lengths[:, None]  # exact rods: unit axes
    first, second = forces[:, 0:two_r:2], forces[:, 1:two_r:2]
    compression = dot3(first - second, axes)
    compression *= 0.5
    push = compression[..., None] * axes
    first -= push
    second += push
    worst = np.sqrt(np.maximum.reduce(dot3(forces, forces), axis=1))
    return Evaluation(state.lengths, state.tensions, forces, compression, worst)


def project_rods(kernel: Kernel, x: np.ndarray) -> None:
    """Move both ends of every rod along it, in place, so that it has exactly its length."""
    ends = x[:, : 2 * kernel.n_rods].reshape(x.shape[0], kernel.n_rods, 2, 3)
    axis = ends[:, :, 1] - ends[:, :, 0]
    length = np.sqrt(dot3(axis, axis))[..., None]
    shift = 0.5 * (length - kernel.rod_lengths[:, None]) / length * axis
    ends[:, :, 0] += shift
    ends[:, :, 1] -= shift
