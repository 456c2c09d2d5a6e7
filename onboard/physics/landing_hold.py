"""Landing that stays: is the shape the controller holds on arrival at rest on the landing face?

After a step the robot reaches its landing face still deformed: the command returns to the neutral
at the actuators' speed (0.05 m/s, up to 2 s for a policy's 0.1 m) while the tip from the edge to
the landing takes 0.2–0.3 s (docs/results/dynamic-world.md). A policy whose deformed shape has its
centre of mass near an edge of the landing face rolls on over that edge.

`hold_margin`: the policy's shape turned onto its landing face (the face `stability.landing`
finds for the step), the signed distance of its centre-of-mass projection from the nearest edge of
that face, positive inside — the smallest h (`stability.heuristic`) over the landing face's edges,
each edge of a quadrilateral on its own facet. With `gravity` the shape is first settled on the
landing face under its weight (`ground.settle`): the sag moves the centre of mass toward the low
side, and that is what decides whether the held shape stays (a held shape at +0.037 m without
gravity rolled on in the dynamic world). −inf where the step lands on no face or the shape does
not settle.

A search asks `hold_margin ≥ hold` (m) of a goal (`GreedySettings.hold`, `MgmcSettings.hold`).

`roll_margin`: whether the energy of the fall can carry the shape on over the far side of its
landing face (a quadrilateral's opposite edge; the nearer of a triangle's two edges through its far
node), asked of a goal by `MgmcSettings.roll` and `build_libraries --mgmc-landing`.

Shapes (B, N, 3) m; rows (B,) step-table rows; outputs (B,) m. Imports numpy and the standard
library only.
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground, stability
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium


def landing_faces(structure: Structure, positions: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(B,) the landing face of each shape (B, N, 3) tipped over its own step row (B,); -1 for none."""
    faces = np.full(positions.shape[0], -1, dtype=np.intp)
    for row in np.unique(rows):
        members = np.flatnonzero(rows == row)
        faces[members] = stability.landing(structure, positions[members], np.array([row])).face[:, 0]
    return faces


def hold_margin(
    structure: Structure, shapes: Equilibrium, rows: np.ndarray, gravity: ground.Gravity | None = None,
    *, broken: object = None, tol: float = 1e-6,
) -> np.ndarray:
    """(B,) m: the hold margin (module docstring) of each shape of `shapes` over its step row `rows` (B,)."""
    table = stability.step_table(structure)
    rows = np.asarray(rows, dtype=np.intp)
    faces = landing_faces(structure, shapes.positions, rows)
    margin = np.full(shapes.batch, -np.inf)
    for face in np.unique(faces[faces >= 0]):
        members = np.flatnonzero(faces == face)
        held = shapes.take(members)
        ok = np.ones(members.size, dtype=bool)
        if gravity is not None:
            held = ground.settle(structure, held, int(face), gravity, broken=broken, tol=tol).equilibrium
            ok = held.converged
        h = stability.heuristic(structure, held.positions, np.flatnonzero(table.base == face)).min(axis=1)
        margin[members] = np.where(ok, h, -np.inf)
    return margin


HOLD_GRAVITY = ground.Gravity()  # the hold is judged under weight: without it, held shapes at +0.037 m rolled on


def holds(structure: Structure, shapes: Equilibrium, rows: np.ndarray, hold: float,
          *, broken: object = None) -> np.ndarray:  # fmt: skip
    """(B,) bool: each shape's step over its step-table row `rows` (B,) (the step the search chose,
    `stability.best_step`) has a hold margin under weight (`HOLD_GRAVITY`) of at least `hold` m."""
    return hold_margin(structure, shapes, rows, HOLD_GRAVITY, broken=broken) >= hold


def roll_margin(structure: Structure, positions: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(B,) m: how much higher the centre of mass of each shape (B, N, 3), tipped over its step row
    (B,), must rise to roll on over the far side of its landing face than it fell from the rotation
    edge a-b: its distance from the far side's line less its distance from the rotation edge's line.
    The far side of a quadrilateral is its edge opposite a-b; a triangle a-b-c rolls on over one of
    its two edges through its far node c, a-c or b-c, so its far side is the nearer of those two
    lines (never farther than node c itself: c lies on both). A rigid body balanced on an edge has
    its centre of mass that high above the ground, so with a margin ≥ 0 the energy of the fall
    cannot carry the held shape on over the far side, however little the impact takes (the tip
    starts from rest over the rotation edge). −inf where the step lands on no face."""
    table = stability.step_table(structure)
    rows = np.asarray(rows, dtype=np.intp)
    faces = landing_faces(structure, positions, rows)
    com = stability.centre_of_mass(structure, positions)
    margin = np.full(positions.shape[0], -np.inf)
    for k in np.flatnonzero(faces >= 0):
        a, b = int(table.a[rows[k]]), int(table.b[rows[k]])
        far = [n for n in structure.faces[faces[k]].nodes if n not in (a, b)]
        if len(far) not in (1, 2):
            raise ValueError(f"landing face {faces[k]} is not a triangle or a quadrilateral (stability.step_table)")
        x, centre = positions[k], com[k]
        if len(far) == 2:
            across = _line_distance(x[far[0]], x[far[1]], centre)
        else:
            across = min(_line_distance(x[a], x[far[0]], centre), _line_distance(x[b], x[far[0]], centre))
        margin[k] = across - _line_distance(x[a], x[b], centre)
    return margin


def _line_distance(p: np.ndarray, q: np.ndarray, point: np.ndarray) -> float:
    """m: distance of `point` (3,) from the line through `p` and `q` (3,)."""
    edge = (q - p) / np.linalg.norm(q - p)
    offset = point - p
    return float(np.linalg.norm(offset - (offset @ edge) * edge))
