"""Rod coordinates: an orthonormal tangent basis of the rod constraints, and the reduced Hessian."""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.physics import mechanics, newton
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.physics.rod_coordinates import RodFrame


def test_reduced_hessian_is_the_projected_full_hessian(twelve_rod):  # every assembly: projected, by cable, by body
    lengths = np.tile(twelve_rod.d_neutral, (2, 1))
    lengths[1, :5] = twelve_rod.d_min[:5]
    result = relax(twelve_rod, lengths)
    kernel = mechanics.kernel_for(twelve_rod, np.zeros(48, dtype=bool), False)
    x = result.positions[:, kernel.order]
    slack = lengths + kernel.rest
    lam = np.random.default_rng(2).normal(size=(2, 12))
    frame = RodFrame.at(x, kernel.n_rods)
    columns = np.stack([frame.expand(np.broadcast_to(e, (2, frame.size))).reshape(2, -1)
                        for e in np.eye(frame.size)], axis=2)  # fmt: skip
    assert np.allclose(columns.transpose(0, 2, 1) @ columns, np.eye(frame.size))  # orthonormal
    assert np.abs(np.einsum("brk,bkm->brm", newton.constraint_jacobian(kernel, x), columns)).max() < 1e-12
    full = newton.lagrangian_hessian(kernel, x, slack, lam)
    projected = columns.transpose(0, 2, 1) @ full @ columns
    assert np.allclose(newton.reduced_hessian(kernel, frame, x, slack, lam), projected, atol=1e-9)
    assert np.allclose(newton._cable_block_hessian(kernel, frame, x, slack, lam), projected, atol=1e-9)
    assert np.allclose(newton._body_block_hessian(kernel, frame, x, slack, lam), projected, atol=1e-9)
    forces = np.random.default_rng(3).normal(size=x.shape)
    assert np.allclose(frame.reduce(forces), np.einsum("bkm,bk->bm", columns, forces.reshape(2, -1)))
