"""Odometry: where the robot is, from the model (no position sensor).

The pose is the model shape (body frame, (N, 3) m) placed in the world by a rotation and a
translation. A landing on a neighbouring face tips the shape about the shared edge by the
model's tip angle, then seats it on the new face. A roll that goes on past it (the twelve-rod's DP
steps in the dynamic world roll over two to four faces) tips over each face the IMU saw gravity
pass (`TipStrikeDetector.rolled`), a gap of up to `BRIDGE` faces filled by the shortest chain of
neighbours. A base corrected from gravity, or a landing no such chain reaches, is seated in place.
The IMU only says which face is down. (Seated in place after each over-roll, the twelve-rod's
odometry was 1.47 m off after ten steps and the planner steered by it; the shortest chain alone,
without the faces passed, took the wrong way round: 2.80 m.)
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose, stability

GROUND_UP = np.array([0.0, 0.0, 1.0])
BRIDGE = 2  # faces: the longest gap between two faces passed that a chain of neighbours fills


def neighbours(structure: Structure) -> list[set[int]]:
    """Per face, the faces that share an edge with it."""
    edges = [{frozenset(e) for e in face.edges()} for face in structure.faces]
    return [{g for g in range(len(edges)) if g != f and edges[f] & edges[g]} for f in range(len(edges))]


def chain(structure: Structure, start: int, waypoints: list[int]) -> list[int]:
    """The faces rolled onto from `start` through `waypoints` in turn, each next to the one before
    (a gap of up to `BRIDGE` faces filled by a shortest chain; a waypoint further away is skipped)."""
    near, faces, here = neighbours(structure), [], start
    for target in waypoints:
        paths = [[here]]
        for _ in range(BRIDGE):
            if target == here:
                break
            paths = [[*p, g] for p in paths for g in sorted(near[p[-1]]) if g not in p]
            found = next((p for p in paths if p[-1] == target), None)
            if found is not None:
                faces += found[1:]
                here = target
                break
    return faces


def tip(structure: Structure, shape: np.ndarray, world: np.ndarray, row: int) -> tuple[np.ndarray, np.ndarray]:
    """(turn (3, 3), pivot (3,) m): the rigid tip of the robot with model `shape` (N, 3) m, placed
    at `world` (N, 3) m, over step-table `row` by the model's tip angle; after it a world point
    p is at turn @ (p - pivot) + pivot."""
    landed = stability.landing(structure, shape[None], np.array([row]))
    angle = float(landed.angle[0, 0])
    pivot, axis = pose.tip_axis(structure, world, row, int(landed.node[0, 0]), angle, GROUND_UP)
    return pose.rotation(axis, angle), pivot


def seated(structure: Structure, world: np.ndarray, face: int) -> np.ndarray:
    """(N, 3) m: the robot at `world` (N, 3) m turned to rest on `face` where it is (the face's
    centroid stays), as `Odometry.seat` turns it."""
    keep = world[list(structure.faces[face].nodes)].mean(axis=0)
    turn, shift = pose.seat(structure, world, face, np.eye(3), keep, GROUND_UP)
    return world @ turn.T + shift


class Odometry:
    """`shape` (N, 3) m body frame; `base` the face it rests on; `rotation` (3, 3), `translation` (3,) m."""

    def __init__(self, structure: Structure, shape: np.ndarray, base: int, position: tuple[float, float]) -> None:
        self.structure, self.shape, self.base = structure, shape, base
        self.rotation, self.translation = pose.seat(structure, shape, base, np.eye(3), np.array([*position, 0.0]),
                                                    GROUND_UP)  # fmt: skip

    def world(self) -> np.ndarray:
        """(N, 3) m: node positions in the world."""
        return self.shape @ self.rotation.T + self.translation

    def gcom(self) -> np.ndarray:
        """(3,) m: the centre of mass projected on the ground."""
        com = stability.centre_of_mass(self.structure, self.world()[None])[0]
        return com - (com @ GROUND_UP) * GROUND_UP

    def face_world(self, face: int) -> np.ndarray:
        """(k, 3) m: the face's nodes in the world."""
        return self.world()[list(self.structure.faces[face].nodes)]

    def set_shape(self, shape: np.ndarray) -> None:
        """A new model shape (after a failure), aligned to the old so the body frame does not drift."""
        self.shape = pose.align_shape(shape, self.shape)

    def land(self, face: int, rolled: list[int] | tuple[int, ...] = ()) -> None:
        """The robot landed on `face`, gravity having passed the faces `rolled` on the way: tip
        over each face of the chain from the base through them to `face`, then seat on `face`."""
        for step in chain(self.structure, self.base, [*rolled, face]):
            self._tip(step)
        self.seat(face)

    def _tip(self, face: int) -> None:
        """Tip about the edge the base shares with the neighbouring `face`, then seat on it."""
        table = stability.step_table(self.structure)
        a, b = sorted(set(self.structure.faces[self.base].nodes) & set(self.structure.faces[face].nodes))
        turn, pivot = tip(self.structure, self.shape, self.world(), table.find(self.base, a, b))
        self.rotation, self.translation = turn @ self.rotation, turn @ (self.translation - pivot) + pivot
        self.seat(face)

    def seat(self, face: int) -> None:
        """Rest on `face` where it is now (its centroid stays)."""
        keep = self.face_world(face).mean(axis=0)
        self.base = face
        self.rotation, self.translation = pose.seat(self.structure, self.shape, face, self.rotation, keep, GROUND_UP)
