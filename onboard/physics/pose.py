"""Rigid-body geometry of a robot on the ground: rotations, seating on a base polygon, tipping.

Shared by the simulated robot and the controller's odometry, so both place a shape the same way.
Rotations are 3 × 3 matrices from the shape (body) frame to the world frame; world z is up.
"""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation by `angle` rad about `axis` (any length)."""
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a onto unit vector b."""
    axis = np.cross(a, b)
    sine, cosine = np.linalg.norm(axis), float(a @ b)
    if sine < 1e-12:
        if cosine > 0:
            return np.eye(3)
        other = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
        return rotation(np.cross(a, other), np.pi)
    return rotation(axis, float(np.arctan2(sine, cosine)))


def face_down(structure: Structure, shape: np.ndarray, face: int) -> np.ndarray:
    """(3,) the outward normal (pointing into the ground) of a face of `shape` (N, 3), body frame:
    of the facet the robot rests on when the face is its base (`stability.resting`)."""
    rows = np.flatnonzero(stability.step_table(structure).base == face)
    margin = stability.resting(structure, shape[None], rows).margin[0]
    row = rows[int(np.argmax(margin))]  # a triangle: every row is the face itself
    return stability.support(structure, shape[None], np.array([row])).down[0, 0]


def seat(structure: Structure, shape: np.ndarray, face: int, turn: np.ndarray, keep: np.ndarray,
         ground_normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(rotation, translation) resting `face` of `shape` on the ground plane through the origin.

    The rotation is the smallest change from `turn` that does it; the face's centroid keeps the
    ground position `keep` (3,) (no sliding)."""
    turned = align(turn @ face_down(structure, shape, face), -ground_normal) @ turn
    nodes = list(structure.faces[face].nodes)
    contact = shape[nodes] @ turned.T
    translation = -(contact @ ground_normal).max() * ground_normal
    centre = contact.mean(axis=0) + translation
    shift = keep - centre
    return turned, translation + shift - (shift @ ground_normal) * ground_normal


def tip_axis(structure: Structure, world: np.ndarray, row: int, node: int, angle: float,
             ground_normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(pivot, unit axis) of the tip over step `row`: a positive rotation by `angle` about the
    axis through the pivot brings `node` of the world shape (N, 3) down onto the ground."""
    table = stability.step_table(structure)
    a, b = world[table.a[row]], world[table.b[row]]
    axis = (b - a) / np.linalg.norm(b - a)
    if abs((rotation(axis, angle) @ (world[node] - a)) @ ground_normal) > 1e-6 * float(structure.rod_lengths.max()):
        axis = -axis
    return a, axis


def align_shape(shape: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """`shape` (N, 3) moved rigidly (rotation, no reflection, and translation) onto `reference`
    in the least-squares sense (Kabsch). Relaxation results carry an arbitrary rigid drift; a body
    frame that an IMU is fixed to must not."""
    a, b = shape - shape.mean(axis=0), reference - reference.mean(axis=0)
    u, _, vt = np.linalg.svd(a.T @ b)
    if np.linalg.det(u @ vt) < 0:
        u[:, -1] *= -1
    return a @ (u @ vt) + reference.mean(axis=0)
