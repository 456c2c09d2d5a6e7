"""Rod-rod contact as a penalty: two rods whose axes come closer than the rod diameter push apart.

Modelled only when the robot file or the caller switches it on (the twelve-rod robot's symmetric
shapes put rods through common points). Closest points between segments follow the standard
clamped segment-segment method; the force is shared between each rod's two ends by the closest
point's position along the rod.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactModel:
    """Rod pairs checked for contact, the rod diameter (m) and the penalty stiffness (N/m)."""

    first: np.ndarray  # (P,) rod index
    second: np.ndarray  # (P,) rod index
    diameter: float
    stiffness: float = 2e4

    @classmethod
    def for_rods(cls, n_rods: int, diameter: float, stiffness: float = 2e4) -> ContactModel:
        first, second = np.triu_indices(n_rods, k=1)
        return cls(first, second, diameter, stiffness)

    @property
    def stiffness_bound(self) -> float:
        """N/m: the most contact stiffness one node can see (for the fictitious mass)."""
        return 2.0 * self.stiffness

    def distances(self, rod_ends: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Closest approach of every rod pair; rod_ends (B, 2R, 3).

        Returns distances (B, P) m, parameters s and t in [0, 1] along the first and second rod,
        and the vector from the second rod's closest point to the first's (B, P, 3).
        """
        ends = rod_ends.reshape(rod_ends.shape[0], -1, 2, 3)
        p1, q1 = ends[:, self.first, 0], ends[:, self.first, 1]
        p2, q2 = ends[:, self.second, 0], ends[:, self.second, 1]
        d1, d2, r = q1 - p1, q2 - p2, p1 - p2
        a = np.einsum("bpk,bpk->bp", d1, d1)
        e = np.einsum("bpk,bpk->bp", d2, d2)
        b = np.einsum("bpk,bpk->bp", d1, d2)
        c = np.einsum("bpk,bpk->bp", d1, r)
        f = np.einsum("bpk,bpk->bp", d2, r)
        denominator = a * e - b * b
        parallel = denominator <= 1e-12 * a * e
        s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denominator), 0, 1))
        t = (b * s + f) / e
        s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
        t = np.clip(t, 0, 1)
        gap = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
        return np.linalg.norm(gap, axis=-1), s, t, gap

    def forces(self, rod_ends: np.ndarray) -> np.ndarray:
        """(B, 2R, 3) N: penalty forces on the rod ends, zero where rods are apart."""
        distance, s, t, gap = self.distances(rod_ends)
        overlap = np.maximum(self.diameter - distance, 0.0)
        direction = gap / np.maximum(distance, 1e-12)[..., None]
        push = (self.stiffness * overlap)[..., None] * direction  # on the first rod
        forces = np.zeros_like(rod_ends)
        out = forces.reshape(rod_ends.shape[0], -1, 2, 3)
        for weight, end in (((1 - s), 0), (s, 1)):
            np.add.at(out, (slice(None), self.first, end), weight[..., None] * push)
        for weight, end in (((1 - t), 0), (t, 1)):
            np.add.at(out, (slice(None), self.second, end), -weight[..., None] * push)
        return forces
