"""Odometry: where the robot is, from the model (no position sensor).

The pose is the model shape (body frame, (N, 3) m) placed in the world by a rotation and a
translation. A landing on a neighbouring face tips the shape about the shared edge by the
model's tip angle, then seats it on the new face; a base corrected from gravity (or a landing
that does not share an edge) is seated in place. The IMU only says which face is down.
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose, stability

GROUND_UP = np.array([0.0, 0.0, 1.0])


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

    def land(self, face: int) -> None:
        """The robot landed on `face`: tip about the edge it shares with the base, then seat."""
        previous = self.base
        shared = set(self.structure.faces[previous].nodes) & set(self.structure.faces[face].nodes)
        if len(shared) == 2 and face != previous:
            table = stability.step_table(self.structure)
            a, b = sorted(shared)
            row = table.find(previous, a, b)
            landed = stability.landing(self.structure, self.shape[None], np.array([row]))
            angle = float(landed.angle[0, 0])
            pivot, axis = pose.tip_axis(self.structure, self.world(), row, int(landed.node[0, 0]), angle, GROUND_UP)
            turn = pose.rotation(axis, angle)
            self.rotation, self.translation = turn @ self.rotation, turn @ (self.translation - pivot) + pivot
        self.seat(face)

    def seat(self, face: int) -> None:
        """Rest on `face` where it is now (its centroid stays)."""
        keep = self.face_world(face).mean(axis=0)
        self.base = face
        self.rotation, self.translation = pose.seat(self.structure, self.shape, face, self.rotation, keep, GROUND_UP)
