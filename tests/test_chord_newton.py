"""Chord Newton (one Cholesky factor reused over several steps) and its blocked triangular solves."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.onboard.physics import mechanics, newton
from tensegrity_roll.onboard.physics.cholesky import Factors, lower_inverse
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax
from tensegrity_roll.onboard.physics.rod_coordinates import RodFrame


def spd(rng, batch, size):
    a = rng.normal(size=(batch, size, size))
    return a @ a.transpose(0, 2, 1) + size * np.eye(size)


@pytest.mark.parametrize("size", [1, 30, 65, 150])
def test_factors_solve_like_numpy_on_any_rows(size):
    rng = np.random.default_rng(size)
    matrix, rhs = spd(rng, 4, size), rng.normal(size=(4, size))
    factors = Factors(4, size)
    assert factors.store(np.arange(4), matrix).all()
    expected = np.linalg.solve(matrix, rhs[..., None])[..., 0]
    assert np.allclose(factors.solve(np.arange(4), rhs), expected, rtol=1e-10, atol=1e-12)
    rows = np.array([3, 1])
    assert np.allclose(factors.solve(rows, rhs[rows]), expected[rows], rtol=1e-10, atol=1e-12)
    several = rng.normal(size=(4, size, 3))  # three right-hand sides per matrix
    assert np.allclose(factors.solve(np.arange(4), several), np.linalg.solve(matrix, several), rtol=1e-10, atol=1e-12)
    assert np.allclose(factors.solve(rows[:1], several[rows[:1]]), np.linalg.solve(matrix[rows[:1]], several[rows[:1]]),
                       rtol=1e-10, atol=1e-12)  # fmt: skip


@pytest.mark.parametrize("size", [1, 65, 300])
def test_factors_of_one_shape_solve_like_numpy(size):
    """A batch of one keeps views of its factor and solves with 2-d products: the same solves."""
    rng = np.random.default_rng(size)
    matrix, rhs, several = spd(rng, 1, size), rng.normal(size=(1, size)), rng.normal(size=(1, size, 3))
    factors = Factors(1, size)
    assert factors.store(np.arange(1), matrix).all()
    assert np.allclose(factors.solve(np.arange(1), rhs), np.linalg.solve(matrix, rhs[..., None])[..., 0], rtol=1e-10,
                       atol=1e-12)  # fmt: skip
    assert np.allclose(factors.solve(np.arange(1), several), np.linalg.solve(matrix, several), rtol=1e-10, atol=1e-12)
    assert not factors.store(np.arange(1), matrix - 1e6 * np.eye(size)).any()


@pytest.mark.parametrize("size", [1, 65, 300])
def test_one_shape_solves_bit_for_bit_as_the_stacked_solve(size):
    """The one-shape path (2-d products on views of the factor: a batch of one, or one row of a
    batch) gives exactly the stacked solve's numbers, so a shape's answer does not depend on its batch."""
    rng = np.random.default_rng(size)
    matrix, rhs, several = spd(rng, 3, size), rng.normal(size=(3, size)), rng.normal(size=(3, size, 4))
    one, three = Factors(1, size), Factors(3, size)
    one.store(np.arange(1), matrix[:1])
    three.store(np.arange(3), matrix)
    stacked, stacked_several = three.solve(np.arange(3), rhs), three.solve(np.arange(3), several)
    assert np.array_equal(one.solve(np.arange(1), rhs[:1]), stacked[:1])
    assert np.array_equal(one.solve(np.arange(1), several[:1]), stacked_several[:1])
    assert np.array_equal(three.solve(np.array([2]), rhs[2:]), stacked[2:])
    assert np.array_equal(three.solve(np.array([2, 0]), several[[2, 0]]), stacked_several[[2, 0]])


def test_a_matrix_that_is_not_positive_definite_is_flagged():
    rng = np.random.default_rng(1)
    matrix = spd(rng, 3, 20)
    matrix[1] -= 1e3 * np.eye(20)
    assert list(Factors(3, 20).store(np.arange(3), matrix)) == [True, False, True]


def test_lower_inverse_inverts_triangular_blocks():
    rng = np.random.default_rng(2)
    lower = np.tril(rng.normal(size=(5, 64, 64))) + 8 * np.eye(64)
    assert np.allclose(lower_inverse(lower) @ lower, np.eye(64), atol=1e-12)


def test_rod_frame_carried_from_a_reference_stays_orthonormal_and_close(twelve_neutral):
    x = twelve_neutral.positions[:, :24].copy()  # rods join nodes (2r, 2r + 1) in this frame: any 24 nodes do
    frame = RodFrame.at(x, 12)
    moved = x + 1e-4 * np.random.default_rng(3).normal(size=x.shape)
    carried = RodFrame.at(moved, 12, frame.normals)
    normals = carried.normals / np.sqrt(0.5)
    axes = moved[:, 1::2] - moved[:, 0::2]
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    assert np.allclose(np.einsum("brki,brkj->brij", normals, normals), np.eye(2))
    assert np.abs(np.einsum("brk,brki->bri", axes, normals)).max() < 1e-12
    assert np.abs(carried.normals - frame.normals).max() < 1e-2


@pytest.mark.parametrize("case", ["random", "broken"])
def test_chord_newton_gives_the_answers_of_plain_newton(twelve_rod, monkeypatch, case):
    """Rigid equilibria are unique near the start, so both paths find the same one. (On a mechanism
    the equilibria form a continuum; the lifted chord path may stop on another point of it, which the
    rigidity check then judges on its own — e.g. six-rod broken at [0, 1]: rigid points found.)"""
    robot = twelve_rod
    rng = np.random.default_rng(4)
    lengths = np.tile(robot.d_neutral, (6, 1))
    for row in lengths[1:]:
        chosen = rng.choice(robot.n_cables, 6, replace=False)
        row[chosen] = rng.uniform(robot.d_min[chosen], robot.d_max[chosen])
    broken = {"random": None, "broken": [5]}[case]
    settings = RelaxSettings(tol=1e-10)
    plain = relax(robot, lengths, broken=broken, settings=settings)
    monkeypatch.setattr(newton, "_CHORD_SIZE", 0)  # the chord path for the small robots too
    chord = relax(robot, lengths, broken=broken, settings=settings)
    assert chord.status == plain.status
    assert np.abs(chord.cable_lengths - plain.cable_lengths).max() <= 1e-9


def test_the_flip_correction_solves_with_the_cables_new_stiffness(twelve_rod, twelve_neutral):
    """A cable that went taut (or slack) since the factorisation: the corrected solve is a solve with the
    matrix whose cable has its new axial stiffness (Woodbury on the stored factor)."""
    kernel = mechanics.kernel_for(twelve_rod, np.zeros(twelve_rod.n_cables, dtype=bool), False)
    x = np.repeat(twelve_neutral.positions[:, kernel.order], 2, axis=0)
    frame = RodFrame.at(x, kernel.n_rods)
    vectors = x[:, kernel.cj] - x[:, kernel.ci]
    lengths = np.sqrt(np.einsum("bck,bck->bc", vectors, vectors))
    flipped = np.zeros((2, twelve_rod.n_cables), dtype=bool)
    flipped[0, 3] = flipped[1, [0, 7]] = True  # one cable in the first shape, two in the second
    slack, taut = lengths.copy(), lengths * (1 - 1e-15)  # zero tension: slack, or taut by a hair
    lam = np.zeros((2, kernel.n_rods))
    before = newton._cable_block_hessian(kernel, frame, x, np.where(flipped, slack, taut), lam)
    after = newton._cable_block_hessian(kernel, frame, x, taut, lam)  # the flipped cables taut now
    shift = 1e4 * np.eye(frame.size)  # positive definite (the neutral's own matrix lacks the lift)
    factors = Factors(2, frame.size)
    assert factors.store(np.arange(2), before + shift).all()
    rhs = np.random.default_rng(5).normal(size=(2, frame.size))
    corrected = newton._flip_corrected(kernel, factors, np.arange(2), frame, x, ~flipped | flipped, flipped, rhs)
    expected = np.linalg.solve(after + shift, rhs[..., None])[..., 0]
    assert np.allclose(corrected, expected, rtol=1e-8, atol=1e-12)
    assert not np.allclose(factors.solve(np.arange(2), rhs), expected, rtol=1e-3)  # the correction matters
    assert factors.store(np.arange(2), after + shift).all()  # and back: the flipped cables gone slack
    back = newton._flip_corrected(kernel, factors, np.arange(2), frame, x, ~flipped, flipped, rhs)
    assert np.allclose(back, np.linalg.solve(before + shift, rhs[..., None])[..., 0], rtol=1e-8, atol=1e-12)
