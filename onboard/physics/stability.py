"""Base polygons, the ground projection of the centre of mass (GCoM) and the heuristic h (Fig. 4).

For a relaxed shape, a base polygon and one of its edges as rotation axis:

* The robot rests on the plane of the base polygon (flat ground, gravity along the polygon's
  outward normal). A four-node polygon that is no longer planar is two hull facets (triangles
  split along the diagonal that leaves every polygon node on the body's side); each edge belongs
  to one of them and its h is judged on that facet. The robot rests on the facet that holds the
  projection of its centre of mass (`resting`): the one whose diagonal margin (signed distance of
  the projected CoM from the diagonal, positive inside the facet) is larger — when the CoM leaves
  one facet over the diagonal it rocks onto the other, so the larger margin is where it ends; when
  both hold it (a nearly planar quad), the deeper one. A step is valid only if its rotation edge
  belongs to the resting facet. Planar polygons give the same plane either way.
* GCoM: the centre of mass projected along that normal onto that plane.
* h: signed distance (m) from the GCoM to the rotation edge's line, in the plane, positive on the
  polygon's side. The robot tips over the edge when h ≤ 0; the more negative, the more reliable.
* Landing: rotating the shape about the edge, the node that reaches the ground first (smallest
  rotation angle) fixes the landing plane; the landing polygon is the face holding the edge and that
  node.

A *step* is (base face, rotation edge, the face on the other side of the edge). A step type (e.g.
CO: closed → open) selects the steps whose base and neighbour kinds match. Shapes are batched:
positions (B, N, 3) m; outputs (B, S) for S steps. Imports numpy and the standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.structure import Structure


@dataclass(frozen=True, eq=False)
class StepTable:
    """Every (base face, rotation edge) of a structure, with the face across that edge.

    S rows. `third` and `fourth` are the base's other nodes (fourth = -1 for triangles).
    """

    base: np.ndarray  # (S,) face index
    a: np.ndarray  # (S,) edge node
    b: np.ndarray  # (S,) edge node
    third: np.ndarray  # (S,) a base node off the edge
    fourth: np.ndarray  # (S,) the other base node off the edge, or -1
    neighbour: np.ndarray  # (S,) face across the edge, or -1
    base_kind: tuple[str, ...]
    neighbour_kind: tuple[str, ...]
    landing_face: np.ndarray  # (S, N): face holding the edge and node n (not the base), or -1
    # (S, 2): for a quadrilateral base, the row of edge (b, third) — on facet (a, b, third) with
    # this row — and the row of edge (fourth, a) — on facet (a, b, fourth); -1 for triangles
    same_facet: np.ndarray
    siblings: np.ndarray  # (S, K): the other rows of the same base, padded with S (a +inf column)

    def select(self, base_kind: str, landing_kind: str) -> np.ndarray:
        """Row indices of the steps from a face of `base_kind` over an edge to `landing_kind`."""
        return np.array(
            [s for s in range(self.base.size)
             if self.base_kind[s] == base_kind and self.neighbour_kind[s] == landing_kind],
            dtype=np.intp,
        )  # fmt: skip

    def find(self, base: int, a: int, b: int) -> int:
        """The row of base face `base` with rotation edge {a, b}; TensegrityError if not an edge."""
        for s in range(self.base.size):
            if self.base[s] == base and {int(self.a[s]), int(self.b[s])} == {a, b}:
                return s
        nodes = self.face_nodes(base)
        edges = ", ".join(f"{nodes[k]}-{nodes[(k + 1) % len(nodes)]}" for k in range(len(nodes)))
        raise TensegrityError(f"{a}-{b} is not an edge of the base {format_nodes(nodes)} (its edges: {edges})")

    def face_nodes(self, base: int) -> list[int]:
        """The nodes of base face `base` in the face's order."""
        s = int(np.flatnonzero(self.base == base)[0])
        return [int(n) for n in (self.a[s], self.b[s], self.third[s], self.fourth[s]) if n >= 0]


def format_nodes(nodes: list[int] | tuple[int, ...]) -> str:
    """A polygon named by its nodes, as the command line takes it: 'I,J,K[,L]'."""
    return ",".join(str(int(n)) for n in nodes)


def _article(word: str) -> str:
    return f"an {word}" if word[:1].lower() in "aeiou" else f"a {word}"


@lru_cache(maxsize=32)
def step_table(structure: Structure) -> StepTable:
    """The (cached) step table of a structure, from its faces."""
    faces = structure.faces
    rows = []
    for f, face in enumerate(faces):
        nodes = face.nodes
        for k, (a, b) in enumerate(face.edges()):
            others = [nodes[(k + 2 + m) % len(nodes)] for m in range(len(nodes) - 2)]
            neighbour = next(
                (g for g, other in enumerate(faces) if g != f and a in other.nodes and b in other.nodes), -1
            )
            rows.append((f, a, b, others[0], others[1] if len(others) > 1 else -1, neighbour))
    columns = np.array(rows, dtype=np.intp).T
    landing_face = np.full((len(rows), structure.n_nodes), -1, dtype=np.intp)
    for s, (f, a, b, *_) in enumerate(rows):
        for g, other in enumerate(faces):
            if g != f and a in other.nodes and b in other.nodes:
                for n in other.nodes:
                    if n not in (a, b):
                        landing_face[s, n] = g
    same_facet = np.full((len(rows), 2), -1, dtype=np.intp)
    for s, (f, a, b, third, fourth, _) in enumerate(rows):
        if fourth >= 0:
            same_facet[s] = [_row_of(rows, f, b, third), _row_of(rows, f, fourth, a)]
    groups = [np.flatnonzero(columns[0] == columns[0][s]) for s in range(len(rows))]
    width = max(len(g) for g in groups) - 1
    siblings = np.full((len(rows), max(width, 1)), len(rows), dtype=np.intp)
    for s, group in enumerate(groups):
        others = group[group != s]
        siblings[s, : others.size] = others
    return StepTable(
        base=columns[0], a=columns[1], b=columns[2], third=columns[3], fourth=columns[4],
        neighbour=columns[5],
        same_facet=same_facet,
        base_kind=tuple(faces[f].kind for f in columns[0]),
        neighbour_kind=tuple(faces[g].kind if g >= 0 else "" for g in columns[5]),
        landing_face=landing_face,
        siblings=siblings,
    )  # fmt: skip


def _row_of(rows: list[tuple], face: int, a: int, b: int) -> int:
    return next(s for s, row in enumerate(rows) if row[0] == face and {row[1], row[2]} == {a, b})


def face_index(structure: Structure, nodes: tuple[int, ...] | list[int]) -> int:
    """Index of the face with exactly these nodes (any order); TensegrityError if none."""
    wanted = set(int(n) for n in nodes)
    for f, face in enumerate(structure.faces):
        if set(face.nodes) == wanted:
            return f
    raise TensegrityError(f"nodes {sorted(wanted)} are not a face of robot {structure.name!r}")


@dataclass
class Support:
    """Ground geometry of each (shape, step). Arrays (B, S, 3) or (B, S)."""

    origin: np.ndarray  # a point on the rotation edge (node a), m
    axis: np.ndarray  # unit vector along the edge, a -> b
    down: np.ndarray  # unit outward normal of the ground plane (points into the ground)
    inward: np.ndarray  # unit in-plane vector, perpendicular to the edge, toward the polygon
    on_fourth: np.ndarray  # (B, S) bool: the edge's facet is (a, b, fourth), else (a, b, third)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u × v over the last axis (length 3), C-ordered: `np.cross`'s arithmetic without its axis
    handling (a fifth of its cost on these small arrays)."""
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        np.multiply(u[..., i], v[..., j], out=out[..., k])
        out[..., k] -= u[..., j] * v[..., i]
    return out


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(B, S) the dot products of (B, S, 3) vectors."""
    return np.einsum("bsk,bsk->bs", u, v)


def support(structure: Structure, positions: np.ndarray, rows: np.ndarray) -> Support:
    """Ground plane and edge frame for steps `rows` of every shape; positions (B, N, 3)."""
    table = step_table(structure)
    a, b = positions[:, table.a[rows]], positions[:, table.b[rows]]
    third = positions[:, table.third[rows]]
    centroid = positions.mean(axis=1, keepdims=True)
    axis = _unit(b - a)

    def outward_normal(c: np.ndarray, a: np.ndarray, axis: np.ndarray) -> np.ndarray:
        n = _unit(_cross(axis, c - a))
        flip = _dot(n, a - centroid) < 0
        return np.where(flip[..., None], -n, n)

    down = outward_normal(third, a, axis)
    quads = np.flatnonzero(table.fourth[rows] >= 0)
    use_fourth = np.zeros(down.shape[:2], dtype=bool)
    if quads.size:
        a_q, down_q = a[:, quads], down[:, quads]
        fourth = positions[:, table.fourth[rows[quads]]]
        # the supporting triangle leaves the other off-edge node on the body side of its plane
        sticks_out = _dot(fourth - a_q, down_q) > 0
        use_fourth[:, quads] = sticks_out
        down[:, quads] = np.where(sticks_out[..., None], outward_normal(fourth, a_q, axis[:, quads]), down_q)
        third[:, quads] = np.where(sticks_out[..., None], fourth, third[:, quads])
    inward = _unit(_cross(down, axis))
    flip = _dot(inward, third - a) < 0
    inward = np.where(flip[..., None], -inward, inward)
    return Support(origin=a, axis=axis, down=down, inward=inward, on_fourth=use_fourth)


def base_support(structure: Structure, positions: np.ndarray, rows: np.ndarray) -> Support:
    """`support` laid out over every step-table row (S columns), computed at the rows of the bases
    of steps `rows` — all that the effective h and the landings of `rows` read — and NaN (False)
    at the others."""
    table = step_table(structure)
    covered = np.flatnonzero(np.isin(table.base, table.base[rows]))
    part = support(structure, positions, covered)
    if covered.size == table.base.size:
        return part

    def spread(values: np.ndarray, fill: float | bool) -> np.ndarray:
        out = np.full((values.shape[0], table.base.size, *values.shape[2:]), fill, dtype=values.dtype)
        out[:, covered] = values
        return out

    return Support(origin=spread(part.origin, np.nan), axis=spread(part.axis, np.nan), down=spread(part.down, np.nan),
                   inward=spread(part.inward, np.nan), on_fourth=spread(part.on_fourth, False))  # fmt: skip


def _gathered(frame: Support, shapes: np.ndarray, rows: np.ndarray | None = None) -> Support:
    """The frame of shapes `shapes` (n,), at their own steps `rows` (n, S') (columns of `frame`),
    or at every step."""
    at = shapes if rows is None else (shapes[:, None], rows)
    return Support(origin=frame.origin[at], axis=frame.axis[at], down=frame.down[at], inward=frame.inward[at],
                   on_fourth=frame.on_fourth[at])  # fmt: skip


def centre_of_mass(structure: Structure, positions: np.ndarray) -> np.ndarray:
    """(B, 3) m: the centre of mass of the shapes (node masses from the robot file)."""
    weights = structure.masses / structure.masses.sum()
    return np.einsum("n,bnk->bk", weights, positions)


def gcom(
    structure: Structure, positions: np.ndarray, rows: np.ndarray, gravity: np.ndarray | None = None
) -> np.ndarray:
    """(B, S, 3) m: the centre of mass projected onto each step's ground plane.

    Along the plane's normal on flat ground; along `gravity` ((B, 3) unit vectors in the shape's
    frame) on an incline.
    """
    return _projected(support(structure, positions, rows), centre_of_mass(structure, positions), gravity)


def _projected(frame: Support, com: np.ndarray, gravity: np.ndarray | None) -> np.ndarray:
    com = com[:, None, :]
    along = frame.down if gravity is None else np.broadcast_to(gravity[:, None, :], frame.down.shape)
    height = np.einsum("bsk,bsk->bs", com - frame.origin, frame.down) / np.einsum("bsk,bsk->bs", along, frame.down)
    return com - height[..., None] * along


def heuristic(
    structure: Structure, positions: np.ndarray, rows: np.ndarray, gravity: np.ndarray | None = None,
    com: np.ndarray | None = None,
) -> np.ndarray:
    """(B, S) m: h for steps `rows`: signed GCoM distance to each rotation edge, positive inside.

    Each edge on its own facet; `com` (B, 3) m overrides the centre of mass of the robot file's
    node masses (a payload, a mass error)."""
    centre = centre_of_mass(structure, positions) if com is None else com
    return _edge_distance(support(structure, positions, rows), centre, gravity)


def _edge_distance(frame: Support, com: np.ndarray, gravity: np.ndarray | None) -> np.ndarray:
    """(B, S) m: h in `frame` of the centre of mass `com` (B, 3)."""
    return _dot(_projected(frame, com, gravity) - frame.origin, frame.inward)


def _line_margin(p: np.ndarray, q: np.ndarray, r: np.ndarray, com: np.ndarray,
                 gravity: np.ndarray | None) -> np.ndarray:  # fmt: skip
    """(B, S) m: the centre of mass (B, 1, 3) projected onto the plane of triangle p, q, r
    ((B, S, 3) each; along its normal, or along `gravity` (B, 1, 3)): its signed distance from
    line p-q, positive toward r."""
    axis = _unit(q - p)
    normal = _unit(_cross(axis, r - p))
    along = normal if gravity is None else np.broadcast_to(gravity, normal.shape)
    height = _dot(com - p, normal) / _dot(along, normal)
    point = com - height[..., None] * along
    inward = _cross(normal, axis)
    flip = _dot(inward, r - p) < 0
    return np.where(flip, -1.0, 1.0) * _dot(point - p, inward)


@dataclass
class Resting:
    """Which facet of each step's base the robot rests on. Arrays (B, S) m, +inf for triangles."""

    diagonal: np.ndarray  # margin of the projected CoM from the diagonal of the edge's facet
    margin: np.ndarray  # half (that margin − the other facet's): ≥ 0 where the robot rests on the
    # edge's facet (on a planar quad, the distance from the diagonal)


def resting(
    structure: Structure, positions: np.ndarray, rows: np.ndarray, gravity: np.ndarray | None = None,
    com: np.ndarray | None = None,
) -> Resting:
    """The resting facet of each step's base (module docstring): for rows `rows`, shapes (B, N, 3)."""
    table = step_table(structure)
    quads = table.fourth[rows] >= 0
    on_fourth = support(structure, positions, rows[quads]).on_fourth if quads.any() else None
    return _resting(structure, positions, rows, on_fourth, centre_of_mass(structure, positions) if com is None
                    else com, gravity)  # fmt: skip


def _resting(structure: Structure, positions: np.ndarray, rows: np.ndarray, on_fourth: np.ndarray | None,
             com: np.ndarray, gravity: np.ndarray | None) -> Resting:  # fmt: skip
    """`resting`, given `Support.on_fourth` (B, Q) of the rows that are quadrilaterals (None: none is)."""
    table = step_table(structure)
    shape = (positions.shape[0], rows.size)
    diagonal, margin = np.full(shape, np.inf), np.full(shape, np.inf)
    quads = table.fourth[rows] >= 0
    if on_fourth is not None:
        q, on_fourth = rows[quads], on_fourth[..., None]
        a, b = positions[:, table.a[q]], positions[:, table.b[q]]
        third, fourth = positions[:, table.third[q]], positions[:, table.fourth[q]]
        # facet (a, b, third): diagonal a-third, the other facet (a, third, fourth);
        # facet (a, b, fourth): diagonal b-fourth, the other facet (b, third, fourth)
        p, r = np.where(on_fourth, b, a), np.where(on_fourth, fourth, third)
        centre = com[:, None, :]
        pull = None if gravity is None else gravity[:, None, :]
        own = _line_margin(p, r, np.where(on_fourth, a, b), centre, pull)
        other = _line_margin(p, r, np.where(on_fourth, third, fourth), centre, pull)
        diagonal[:, quads] = own
        margin[:, quads] = 0.5 * (own - other)
    return Resting(diagonal=diagonal, margin=margin)


H_DECIMALS = 9  # effective heuristics are rounded to 1e-9 m, so that rounding-level differences between
# symmetric steps (~1e-15 m) tie, bar values astride a rounding boundary, and the first in a fixed order wins
# (docs/numerics.md, "Ties")


def effective_heuristic(
    structure: Structure, positions: np.ndarray, rows: np.ndarray, gravity: np.ndarray | None = None,
    com: np.ndarray | None = None, *, frame: Support | None = None,
) -> np.ndarray:
    """(B, S) m: max(h, h − h_other) for steps `rows`, ≤ 0 exactly when the robot takes the step.

    h_other is the smallest h of the other edges of the facet the edge belongs to (the diagonal
    of a quadrilateral included). The robot tips over the resting facet's edge whose h is
    smallest, so a step is taken only when its own edge is that one. An edge off the resting
    facet scores at least the facet's margin (> 0): the robot is not standing on it. `frame`:
    `base_support` of these shapes and rows, when the caller has it. Rounded to 1e-9 m (`H_DECIMALS`).
    """
    table = step_table(structure)
    frame = base_support(structure, positions, rows) if frame is None else frame
    centre = centre_of_mass(structure, positions) if com is None else com
    h_all = _edge_distance(frame, centre, gravity)
    padded = np.concatenate([h_all, np.full((h_all.shape[0], 1), np.inf)], axis=1)
    h = h_all[:, rows]
    others = padded[:, table.siblings[rows]].min(axis=2)
    quads = table.fourth[rows] >= 0
    if quads.any():
        q = rows[quads]
        on_fourth = frame.on_fourth[:, q]
        rest = _resting(structure, positions, q, on_fourth, centre, gravity)
        neighbour = np.where(on_fourth, table.same_facet[q, 1], table.same_facet[q, 0])
        others[:, quads] = np.minimum(np.take_along_axis(h_all, neighbour, axis=1), rest.diagonal)
    effective = np.maximum(h, h - others)
    if quads.any():
        effective[:, quads] = np.maximum(effective[:, quads], np.where(rest.margin < 0, -rest.margin, -np.inf))
    return np.round(effective, H_DECIMALS)


LANDING_TIE = 1e-6  # rad: landing angles closer than this are simultaneous


@dataclass
class Landing:
    """Result of tipping about an edge. Arrays (B, S)."""

    node: np.ndarray  # the node that touches first
    angle: np.ndarray  # rad, rotation needed until it touches
    face: np.ndarray  # index of the landing face, -1 if no face holds the edge and that node


def landing(structure: Structure, positions: np.ndarray, rows: np.ndarray, *,
            frame: Support | None = None) -> Landing:  # fmt: skip
    """Rotate each shape about each step's edge (away from the polygon) until a node lands;
    `frame`: `support` of these rows, when the caller has it."""
    frame = support(structure, positions, rows) if frame is None else frame
    return _landing(structure, positions, np.broadcast_to(rows, frame.on_fourth.shape), frame)


def landing_of(structure: Structure, positions: np.ndarray, rows: np.ndarray, frame: Support) -> np.ndarray:
    """(B,) the landing face of shape b tipping over its own step rows[b] (-1 when no face), given
    `frame`, the `support` of every step-table row for these shapes."""
    own = rows[:, None]
    return _landing(structure, positions, own, _gathered(frame, np.arange(rows.size), own)).face[:, 0]


def _landing(structure: Structure, positions: np.ndarray, rows: np.ndarray, frame: Support) -> Landing:
    """`landing` over rows (B, S), each shape its own; `frame` their support."""
    table = step_table(structure)
    rel = positions[:, None, :, :] - frame.origin[:, :, None, :]  # (B, S, N, 3)
    beyond = -np.einsum("bsnk,bsk->bsn", rel, frame.inward)  # horizontal distance past the edge
    height = -np.einsum("bsnk,bsk->bsn", rel, frame.down)  # above the ground
    angle = np.arctan2(height, beyond)
    scale = float(structure.rod_lengths.max())
    on_axis = np.hypot(height, beyond) < 1e-9 * scale  # distance from the edge's line, no cancellation
    shapes, steps = np.indices(rows.shape, sparse=True)
    on_axis[shapes, steps, table.a[rows]] = True  # the edge's own nodes, whatever rounding says
    on_axis[shapes, steps, table.b[rows]] = True
    angle = np.where(on_axis | (angle <= 1e-9), np.inf, angle)
    # nodes that touch together (a polygon lands flat) tie to ~1e-12 rad: among them prefer one that
    # forms a face with the edge, so a flat landing is named by its polygon, not by rounding
    faces = table.landing_face[rows]  # (B, S, N)
    node = (angle + np.where(faces >= 0, 0.0, LANDING_TIE)).argmin(axis=2)
    first = np.take_along_axis(angle, node[..., None], axis=2)[..., 0]
    return Landing(node=node, angle=first, face=np.take_along_axis(faces, node[..., None], axis=2)[..., 0])


@dataclass(frozen=True)
class StepChoice:
    """Which steps the heuristic ranges over: rows of the step table, and their description."""

    rows: np.ndarray
    step_type: str | None
    landing_kind: str | None


def step_choice(
    structure: Structure, step_type: str | None = None, base: int | None = None,
    edge: tuple[int, int] | None = None,
) -> StepChoice:
    """All qualifying steps of a step type, or the one (base, edge); TensegrityError if none."""
    table = step_table(structure)
    kind = structure.step_type(step_type) if step_type else None
    if base is not None:
        if edge is None:
            raise TensegrityError("a base polygon needs a rotation edge (--axis I-J)")
        row = table.find(base, *edge)
        if kind is not None and (table.base_kind[row] != kind.base or table.neighbour_kind[row] != kind.landing):
            raise TensegrityError(
                f"{kind.name} goes from {_article(kind.base)} face to {_article(kind.landing)} one; the base "
                f"{format_nodes(table.face_nodes(base))} is {table.base_kind[row]} and its edge {edge[0]}-{edge[1]} "
                f"leads to {_article(table.neighbour_kind[row] or 'unbounded')} face"
            )
        landing_kind = kind.landing if kind else table.neighbour_kind[row]
        return StepChoice(np.array([row]), kind.name if kind else None, landing_kind)
    if kind is None:
        raise TensegrityError("give a step type or a base polygon with a rotation edge")
    rows = table.select(kind.base, kind.landing)
    if not rows.size:
        raise TensegrityError(f"robot {structure.name!r} has no {kind.name} step")
    return StepChoice(rows, kind.name, kind.landing)


def landing_ok(structure: Structure, positions: np.ndarray, choice: StepChoice, *,
               frame: Support | None = None) -> np.ndarray:  # fmt: skip
    """(B, S) bool: tipping over each chosen step lands on a face of the step's landing kind
    (`frame`: `support` of the chosen rows, when the caller has it)."""
    return landing_kinds(structure, choice.landing_kind)[landing(structure, positions, choice.rows, frame=frame).face]


def landing_kinds(structure: Structure, kind: str | None) -> np.ndarray:
    """(F + 1,) bool: which faces are of `kind`, and False for face index -1 (no face)."""
    return np.array([f.kind == kind for f in structure.faces] + [False])


def best_step(structure: Structure, positions: np.ndarray, choice: StepChoice) -> tuple[np.ndarray, np.ndarray]:
    """(B,) the effective heuristic of the best chosen step, and (B,) its step-table row.

    The effective heuristic (`effective_heuristic`) equals h when the step's edge comes first, it
    is ≤ 0 exactly when the step is taken, and it still ranks shapes that tip the wrong way. A
    step that would land on the wrong kind of face scores +inf (as does a NaN h). Among equal h
    the first chosen row wins; a shape with no step scores +inf at the first chosen row.
    """
    frame = base_support(structure, positions, choice.rows)  # once, for the effective h and the landings
    effective = effective_heuristic(structure, positions, choice.rows, frame=frame)
    return _first_landing_right(structure, positions, choice, effective, frame)


def _first_landing_right(structure: Structure, positions: np.ndarray, choice: StepChoice, effective: np.ndarray,
                         frame: Support) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """`best_step` from the effective h (B, S) of the chosen steps and the support of every row.
    Landings are computed best h first (a stable sort: among equal h the first row), and only
    until one lands right — for most shapes the first."""
    kinds = landing_kinds(structure, choice.landing_kind)
    order = np.argsort(effective, axis=1, kind="stable")
    ranked = np.take_along_axis(effective, order, axis=1)
    h, pick = np.full(effective.shape[0], np.inf), np.zeros(effective.shape[0], dtype=np.intp)
    pending = np.arange(effective.shape[0])
    for rank in range(effective.shape[1]):
        pending = pending[np.isfinite(ranked[pending, rank])]
        if not pending.size:
            break
        columns = order[pending, rank]
        right = kinds[landing_of(structure, positions[pending], choice.rows[columns], _gathered(frame, pending))]
        h[pending[right]], pick[pending[right]] = ranked[pending[right], rank], columns[right]
        pending = pending[~right]
    return h, choice.rows[pick]
