"""The symmetry group of a robot, and how its elements act on faces, edges, cables and policies.

An element is a node permutation that maps rods to rods, cables to cables and faces to faces of
the same kind, and is realised by an orthogonal map (rotation or reflection) of the relaxed
neutral shape. The six-rod has 24 elements, the twelve-rod 48. One policy then serves every
(base, edge) in its orbit. Imports numpy and the standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics.relax import relax


@dataclass(frozen=True)
class Symmetry:
    """One group element: node permutation (node i -> nodes[i]), cable permutation, matrix."""

    nodes: tuple[int, ...]
    cables: tuple[int, ...]  # cable c -> cables[c]
    matrix: np.ndarray  # (3, 3) orthogonal, acting on centred neutral positions

    @property
    def is_reflection(self) -> bool:
        return bool(np.linalg.det(self.matrix) < 0)

    def map_nodes(self, nodes: tuple[int, ...] | list[int]) -> tuple[int, ...]:
        return tuple(self.nodes[n] for n in nodes)

    def map_lengths(self, lengths: np.ndarray) -> np.ndarray:
        """Per-cable values (C,) carried to the image cables."""
        mapped = np.empty_like(lengths)
        mapped[list(self.cables)] = lengths
        return mapped

    def map_cable_set(self, cables: frozenset[int]) -> frozenset[int]:
        return frozenset(self.cables[c] for c in cables)


def _graph_automorphisms(structure: Structure) -> list[tuple[int, ...]]:
    n = structure.n_nodes
    neighbours = [set() for _ in range(n)]
    for i, j in structure.cables:
        neighbours[i].add(int(j))
        neighbours[j].add(int(i))
    partner = {}
    for i, j in structure.rods:
        partner[int(i)], partner[int(j)] = int(j), int(i)
    order, seen = [0], {0}
    for node in order:
        for other in sorted(neighbours[node] | ({partner[node]} if node in partner else set())):
            if other not in seen:
                seen.add(other)
                order.append(other)
    order += [v for v in range(n) if v not in seen]
    found: list[tuple[int, ...]] = []
    image: dict[int, int] = {}
    used: set[int] = set()

    def consistent(node: int, target: int) -> bool:
        if len(neighbours[node]) != len(neighbours[target]) or (node in partner) != (target in partner):
            return False
        for other in neighbours[node]:
            if other in image and image[other] not in neighbours[target]:
                return False
        return not (node in partner and partner[node] in image and image[partner[node]] != partner[target])

    def extend(depth: int) -> None:
        if depth == n:
            found.append(tuple(image[v] for v in range(n)))
            return
        node = order[depth]
        for target in range(n):
            if target not in used and consistent(node, target):
                image[node] = target
                used.add(target)
                extend(depth + 1)
                del image[node]
                used.discard(target)

    extend(0)
    return found


@lru_cache(maxsize=16)
def symmetry_group(structure: Structure, tolerance: float = 1e-6) -> tuple[Symmetry, ...]:
    """All symmetries of the structure's relaxed neutral shape (identity first)."""
    neutral = relax(structure).positions[0]
    centred = neutral - neutral.mean(axis=0)
    scale = float(np.abs(centred).max())
    faces = {frozenset(f.nodes): f.kind for f in structure.faces}
    elements = []
    for perm in _graph_automorphisms(structure):
        target = centred[list(perm)]
        u, _, vt = np.linalg.svd(centred.T @ target)
        matrix = (u @ vt).T
        if np.abs(centred @ matrix.T - target).max() > tolerance * scale:
            continue
        if any(faces.get(frozenset(perm[n] for n in nodes)) != kind for nodes, kind in faces.items()):
            continue
        cables = tuple(structure.cable_index(perm[i], perm[j]) for i, j in structure.cables)
        elements.append(Symmetry(nodes=perm, cables=cables, matrix=matrix))
    elements.sort(key=lambda g: g.nodes != tuple(range(structure.n_nodes)))
    return tuple(elements)


def face_image(structure: Structure, element: Symmetry, face: int) -> int:
    """Index of the face that `element` maps face `face` to."""
    wanted = frozenset(element.map_nodes(structure.faces[face].nodes))
    return next(f for f, other in enumerate(structure.faces) if frozenset(other.nodes) == wanted)


def elements_between(
    structure: Structure, source: tuple[int, tuple[int, int]], target: tuple[int, tuple[int, int]]
) -> list[Symmetry]:
    """Group elements mapping (face, edge) `source` onto `target` (the edge as an unordered pair)."""
    (face, edge), (to_face, to_edge) = source, target
    wanted_nodes, wanted_edge = frozenset(structure.faces[to_face].nodes), frozenset(to_edge)
    return [
        g for g in symmetry_group(structure)
        if frozenset(g.map_nodes(structure.faces[face].nodes)) == wanted_nodes
        and frozenset(g.map_nodes(edge)) == wanted_edge
    ]  # fmt: skip


def stabilising_mirror(structure: Structure, face: int, edge: tuple[int, int]) -> Symmetry | None:
    """A reflection that maps the face and the edge onto themselves (for symmetric searches)."""
    for g in elements_between(structure, (face, edge), (face, edge)):
        if g.is_reflection:
            return g
    return None
