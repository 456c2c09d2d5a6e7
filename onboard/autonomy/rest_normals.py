"""The robot at rest, as the IMU and the planner see it: per face, the shape resting on it under its weight.

The detector (`imu_detect`) judges the tilt and the landings against each face's outward normal in
the body frame. Those of the gravity-free model shape are off by the sag: for the intact six-rod a
little, after a six-rod cable break by 8–14° (the dynamic world) — near the 15° tip threshold, so
a robot lying still on its base looked tipped. Here the shape is settled on every face at once
(`ground.settle`, batched), each settled shape is put in the body frame by the least-squares fit of
all its nodes to `reference` (Kabsch, as the fitted IMU frame is), and its own face's normal is
taken there by the physical resting-facet rule (`pose.face_down`). A face whose shape does not
settle, or does not rest on it (a ground reaction comes out negative: the robot would tip off it,
which after a break may be the face it stood on), keeps the gravity-free normal.

**The support polygon.** A soft or damaged robot sags onto more nodes than its base face's: the
six-rod with 0-4 broken rests on [1, 7, 10] with node 3 on the ground too (the quadrilateral
1-10-7-3 of the faces [1, 7, 10] and [1, 3, 7]), on [1, 10, 8] with 3 and 6 down (a pentagon), and
on [0, 4, 8] and [0, 2, 4] alike (the facet the break merges) — measured so in the dynamic world.
The faces of one such polygon are one rest: the IMU cannot tell them apart (it swaps their names as
the robot sags), and an edge that two faces of the rest share (1-7 of 1-10-7-3) is no step: the
robot only shifts its weight onto the other face and back (measured: two "no tip" steps over 1-7
and over 1-8 in the dynamic break scene). `RestModel` keeps per face the contact nodes of its
settled shape (`same_rest`) and whether that shape rests on f at all: the steps out of a rest are
taken from its faces that do (`steps_from`: [1, 3, 7] and [1, 6, 3] do not — their settled shapes
have no equilibrium on them — and the steps planned from them over 3-7 and 3-6 never tipped, while
those from [1, 10, 8] and [1, 7, 10] over 1-10 did); where the shape does not settle, the face's
own nodes.
(The convex hull of the contacts was tried as the support polygon: node 1 of the pentagon lies 5 cm
inside the hull edge 3-10, so 1-10 was no step by it, yet the steps over 1-10 tipped, and those over
the hull edges 3-6 and 6-8 did not: the rest's own face edges are kept.)

`RestNormals` runs the computation on a `worker.Worker` (beside the loop on the robot: a batched
settle takes tenths of a second; inline on the bench). Units: m; normals are unit (F, 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tensegrity_roll.onboard.autonomy.worker import Worker
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground, pose
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium

SETTLE_TOL = 1e-3  # N: a normal needs no tighter equilibrium
Edge = frozenset[int]


def face_normals(structure: Structure, shape: np.ndarray) -> np.ndarray:
    """(F, 3): every face's outward normal (into the ground) of `shape` (N, 3), body frame."""
    return np.array([pose.face_down(structure, shape, f) for f in range(len(structure.faces))])


@dataclass(frozen=True)
class RestModel:
    """Per face f: `normals[f]` (F, 3) body frame and `contacts[f]` the nodes on the ground when the
    robot rests on f (module docstring)."""

    normals: np.ndarray
    contacts: tuple[frozenset[int], ...]
    rests: tuple[bool, ...]  # the settled shape rests on the face (converged, no ground reaction < 0)

    def same_rest(self, structure: Structure, f: int, g: int) -> bool:
        """Faces f and g are one rest: either lies on the ground whole when the robot rests on the other."""
        return f == g or set(structure.faces[g].nodes) <= self.contacts[f] or \
            set(structure.faces[f].nodes) <= self.contacts[g]

    def rest_of(self, structure: Structure, face: int) -> list[int]:
        """The faces that are one rest with `face`, the one whose settled shape has the most
        contacts first (`face` itself among equals): its support polygon is the rest's."""
        faces = [g for g in range(len(structure.faces)) if self.same_rest(structure, face, g)]
        return sorted(faces, key=lambda g: (-len(self.contacts[g]), g != face))

    def steps_from(self, structure: Structure, base: int) -> list[tuple[int, Edge]]:
        """(face, rotation edge): the steps out of the rest the robot has on `base` — every edge that
        no other face of that rest shares, of each face of it that the robot rests on (the base
        first; the base alone when none does)."""
        rest = sorted(self.rest_of(structure, base), key=lambda g: g != base)
        edges = [frozenset(e) for g in rest for e in structure.faces[g].edges()]
        return [(g, frozenset(e)) for g in [g for g in rest if self.rests[g]] or [base]
                for e in structure.faces[g].edges() if edges.count(frozenset(e)) == 1]  # fmt: skip


def rest_model(structure: Structure, free: Equilibrium, reference: np.ndarray, broken: list[int]) -> RestModel:
    """The rest model (module docstring) of the shape `free` (one gravity-free equilibrium, relaxed
    with the cables `broken`), normals in the body frame of `reference` (N, 3) m."""
    faces = len(structure.faces)
    normals = face_normals(structure, pose.align_shape(free.positions[0], reference))
    contacts = [frozenset(f.nodes) for f in structure.faces]
    grounded = ground.settle(structure, free.take(np.zeros(faces, dtype=np.intp)), np.arange(faces),
                             broken=broken, tol=SETTLE_TOL)  # fmt: skip
    resting = grounded.equilibrium.converged & np.all(grounded.reactions >= -SETTLE_TOL, axis=1)
    for face in np.flatnonzero(resting):
        shape = pose.align_shape(grounded.equilibrium.positions[face], reference)
        normals[face] = pose.face_down(structure, shape, int(face))
        contacts[face] |= frozenset(int(n) for n in np.flatnonzero(grounded.contact[face]))
    return RestModel(normals, tuple(contacts), tuple(bool(r) for r in resting))


class RestNormals:
    """`request(free, broken)` starts the computation for a new model shape (the newest request
    wins: an older one still running is forgotten); `take()` returns its `RestModel` once, when done."""

    def __init__(self, structure: Structure, reference: np.ndarray, background: bool) -> None:
        self.structure, self.reference = structure, reference.copy()
        self._worker = Worker(background, "rest-normals")

    @property
    def pending(self) -> bool:
        """A requested computation is still running (never on the bench: it runs inline)."""
        return self._worker.busy

    def request(self, free: Equilibrium, broken: list[int]) -> None:
        self._worker.drop()
        self._worker.start(rest_model, self.structure, free, self.reference, list(broken))

    def take(self) -> RestModel | None:
        """The newest requested model once computed, else None."""
        done, model = self._worker.take()
        return model if done else None

    def close(self) -> None:
        self._worker.close()
