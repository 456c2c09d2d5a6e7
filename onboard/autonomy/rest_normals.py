"""The face normals an IMU sees at rest: of the shape resting on each face under its weight.

The detector (`imu_detect`) judges the tilt and the landings against each face's outward normal in
the body frame. Those of the gravity-free model shape are off by the sag: for the intact six-rod a
little, after a six-rod cable break by 8–14° (the dynamic world) — near the 15° tip threshold, so
a robot lying still on its base looked tipped. Here the shape is settled on every face at once
(`ground.settle`, batched), each settled shape is put in the body frame by the least-squares fit of
all its nodes to `reference` (Kabsch, as the fitted IMU frame is), and its own face's normal is
taken there by the physical resting-facet rule (`pose.face_down`). A face whose shape does not
settle, or does not rest on it (a ground reaction comes out negative: the robot would tip off it,
which after a break may be the face it stood on), keeps the gravity-free normal.

`RestNormals` runs the computation on a `worker.Worker` (beside the loop on the robot: a batched
settle takes tenths of a second; inline on the bench). Units: m; normals are unit (F, 3).
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.autonomy.worker import Worker
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground, pose
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium

SETTLE_TOL = 1e-3  # N: a normal needs no tighter equilibrium


def face_normals(structure: Structure, shape: np.ndarray) -> np.ndarray:
    """(F, 3): every face's outward normal (into the ground) of `shape` (N, 3), body frame."""
    return np.array([pose.face_down(structure, shape, f) for f in range(len(structure.faces))])


def rest_normals(structure: Structure, free: Equilibrium, reference: np.ndarray, broken: list[int]) -> np.ndarray:
    """(F, 3): face f's outward normal of the shape `free` (one gravity-free equilibrium, relaxed
    with the cables `broken`) resting on face f under its weight, in the body frame of `reference`
    (N, 3) m; the gravity-free normal where that shape does not settle or does not rest there."""
    faces = len(structure.faces)
    normals = face_normals(structure, pose.align_shape(free.positions[0], reference))
    grounded = ground.settle(structure, free.take(np.zeros(faces, dtype=np.intp)), np.arange(faces),
                             broken=broken, tol=SETTLE_TOL)  # fmt: skip
    resting = grounded.equilibrium.converged & np.all(grounded.reactions >= -SETTLE_TOL, axis=1)
    for face in np.flatnonzero(resting):
        shape = pose.align_shape(grounded.equilibrium.positions[face], reference)
        normals[face] = pose.face_down(structure, shape, int(face))
    return normals


class RestNormals:
    """`request(free, broken)` starts the computation for a new model shape (the newest request
    wins: an older one still running is forgotten); `take()` returns its normals once, when done."""

    def __init__(self, structure: Structure, reference: np.ndarray, background: bool) -> None:
        self.structure, self.reference = structure, reference.copy()
        self._worker = Worker(background, "rest-normals")

    @property
    def pending(self) -> bool:
        """A requested computation is still running (never on the bench: it runs inline)."""
        return self._worker.busy

    def request(self, free: Equilibrium, broken: list[int]) -> None:
        self._worker.drop()
        self._worker.start(rest_normals, self.structure, free, self.reference, list(broken))

    def take(self) -> np.ndarray | None:
        """(F, 3) the newest requested normals once computed, else None."""
        done, normals = self._worker.take()
        return normals if done else None

    def close(self) -> None:
        self._worker.close()
