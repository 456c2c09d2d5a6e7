"""When a step returns to the neutral: the release rule of the controller (and of `tensegrity robustness`).

Held to the strike, a fast tip rolls on over the planned face with the deformation still applied;
released as soon as the detector flags the tip, a slow one falls back onto its base
(docs/results/dynamic-world.md). Between the two: release once the step is committed — once the
**neutral** shape, at the attitude the IMU reports, has its centre of mass beyond the rotation
edge (by `angle` rad about the edge). Returning to the neutral then cannot stop the tip, and the
neutral shape rests on the landing face with its centre of mass well inside it.

`EdgeCrossing` precomputes the geometry of one step from the neutral shape (body frame, the frame
the detector's gravity estimate `down` is in); `past(down)` is the angle (rad) by which the
centre of mass is beyond the vertical plane through the edge — negative while it is over the base.
Imports numpy and the standard library only.
"""

from __future__ import annotations

import math

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.policies.policy import Policy


def moment(policy: Policy | None, default: str) -> str:
    """The moment a step of `policy` returns to the neutral: the policy's own (`Policy.release`,
    measured in the dynamic world) when its library records one, else `default`."""
    return (policy.release if policy is not None else None) or default


class EdgeCrossing:
    """One step's rotation edge (nodes `axis`), landing face and the neutral `shape` (N, 3) m, body frame."""

    def __init__(self, structure: Structure, shape: np.ndarray, axis: tuple[int, int], landing: int) -> None:
        shape = np.asarray(shape, float)
        self.origin = shape[axis[0]]
        edge = shape[axis[1]] - self.origin
        self.edge = edge / np.linalg.norm(edge)
        com = stability.centre_of_mass(structure, shape[None])[0] - self.origin
        self.com = com - (com @ self.edge) * self.edge  # the lever arm, perpendicular to the edge
        self.lever = float(np.linalg.norm(self.com))
        nodes = [n for n in structure.faces[landing].nodes if n not in axis]
        self.landing_side = shape[nodes].mean(axis=0) - self.origin

    def past(self, down: np.ndarray) -> float:
        """rad: how far the centre of mass is beyond the edge's vertical plane for gravity `down`
        (unit, body frame); negative on the base's side."""
        normal = np.cross(self.edge, np.asarray(down, float))
        size = float(np.linalg.norm(normal))
        if size < 1e-9 or self.lever < 1e-9:
            return 0.0
        normal /= size
        side = 1.0 if normal @ self.landing_side >= 0 else -1.0
        return math.asin(max(-1.0, min(1.0, side * float(normal @ self.com) / self.lever)))

    def committed(self, down: np.ndarray | None, angle: float) -> bool:
        """The neutral shape's centre of mass is at least `angle` rad beyond the edge."""
        return down is not None and self.past(down) >= angle
