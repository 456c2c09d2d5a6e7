"""The rigidity check's pieces: rigid motions in rod coordinates."""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.physics import rigidity
from tensegrity_roll.onboard.physics.rod_coordinates import RodFrame


def _node_rigid_motions(x: np.ndarray) -> np.ndarray:
    """(B, N, 3, 6) unit-norm translations and rotations about the centroid, as node vectors."""
    c = x - x.mean(axis=1, keepdims=True)
    motions = np.stack([np.broadcast_to(e, x.shape) for e in np.eye(3)] + [np.cross(e, c) for e in np.eye(3)],
                       axis=-1)  # fmt: skip
    return motions / np.linalg.norm(motions, axis=(1, 2), keepdims=True)


def test_reduced_rigid_basis_is_the_reduced_node_motions():  # rods and two nodes on no rod
    rng = np.random.default_rng(5)
    x = rng.normal(size=(3, 2 * 4 + 2, 3))
    rod_lengths = np.linalg.norm(x[:, 1:8:2] - x[:, 0:8:2], axis=-1)[0]
    x[:, 1:8:2] = x[:, 0:8:2] + (x[:, 1:8:2] - x[:, 0:8:2]) * (
        rod_lengths / np.linalg.norm(x[:, 1:8:2] - x[:, 0:8:2], axis=-1))[..., None]  # fmt: skip
    frame = RodFrame.at(x, 4)
    expected = frame.reduce(_node_rigid_motions(x))
    assert np.allclose(rigidity.reduced_rigid_basis(frame, x, rod_lengths), expected, atol=1e-12)
    assert np.allclose(frame.expand(expected[..., 3]), _node_rigid_motions(x)[..., 3], atol=1e-12)  # in T's range
