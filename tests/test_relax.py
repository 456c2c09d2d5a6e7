"""Dynamic relaxation: equilibria, invariances, closed forms, an independent solution, edge cases."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.onboard.model.structure import structure_from_dict
from tensegrity_roll.onboard.physics import relax_kernel
from tensegrity_roll.onboard.physics.relax import RelaxInputError, RelaxSettings, relax
from tensegrity_roll.tools.robotgen import sphere


def random_actuations(structure, count, seed, retract=(1, 8)):
    rng = np.random.default_rng(seed)
    lengths = np.tile(structure.d_neutral, (count, 1))
    for row in lengths:
        chosen = rng.choice(structure.n_cables, rng.integers(*retract), replace=False)
        row[chosen] = rng.uniform(structure.d_min[chosen], structure.d_max[chosen])
    return lengths


def assert_equilibrium(structure, result, tol=1e-6):
    assert all(s == "converged" for s in result.status), result.status
    assert np.all(result.residual <= tol)
    assert np.all(result.rod_length_error <= 1e-9 * structure.rod_lengths.max())
    assert np.all(np.isfinite(result.positions))
    # Recompute the balance independently of the solver: cable forces plus rod forces.
    x = result.positions
    forces = np.zeros_like(x)
    for c, (i, j) in enumerate(structure.cables):
        vec = x[:, j] - x[:, i]
        unit = vec / np.linalg.norm(vec, axis=1, keepdims=True)
        forces[:, i] += result.tensions[:, c, None] * unit
        forces[:, j] -= result.tensions[:, c, None] * unit
    for r, (i, j) in enumerate(structure.rods):
        unit = (x[:, j] - x[:, i]) / structure.rod_lengths[r]
        forces[:, i] -= result.rod_compression[:, r, None] * unit
        forces[:, j] += result.rod_compression[:, r, None] * unit
    assert np.abs(forces).max() <= 2 * tol


@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_random_actuations_reach_equilibrium(robot, request):
    structure = request.getfixturevalue(robot)
    lengths = random_actuations(structure, 12, seed=3)
    result = relax(structure, lengths)
    assert_equilibrium(structure, result)
    stretch = (result.cable_lengths - lengths) / structure.springs_per_cable - structure.rest_length
    assert np.allclose(result.tensions, structure.stiffness * np.maximum(stretch, 0))


def test_batch_equals_single_runs(six_rod):
    lengths = random_actuations(six_rod, 4, seed=5)
    batch = relax(six_rod, lengths)
    for b in range(4):
        single = relax(six_rod, lengths[b])
        assert np.allclose(single.cable_lengths[0], batch.cable_lengths[b], atol=1e-8)


@pytest.mark.parametrize("settings", [RelaxSettings(polish=False), RelaxSettings(polish=False, max_iterations=37),
                                      RelaxSettings(polish=False, dtype="float32", tol=1e-3)],
                         ids=["converged", "cap", "float32"])  # fmt: skip
@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_one_shapes_loop_takes_the_batched_loops_steps(robot, settings, request):
    """A single shape relaxes in its own loop (relax_kernel._relax_one), a batch in the batched one:
    the same steps, restarts, statuses and reasons, shapes equal to rounding (the two loops' matrix
    products run in different BLAS kernels)."""
    structure = request.getfixturevalue(robot)
    lengths = random_actuations(structure, 4, seed=11)
    batch = relax(structure, np.repeat(lengths, 2, axis=0), settings=settings)
    for b in range(4):
        one = relax(structure, lengths[b], settings=settings)
        for k in (2 * b, 2 * b + 1):
            assert (one.iterations[0], one.ke_resets[0]) == (batch.iterations[k], batch.ke_resets[k])
            assert (one.status[0], one.reason[0]) == (batch.status[k], batch.reason[k])
            rounding = 1e-5 if settings.dtype == "float32" else 1e-12  # m
            assert np.abs(one.positions[0] - batch.positions[k]).max() < rounding


@pytest.fixture(scope="module")
def sphere16():
    """A generated sphere of 16 rods: 32 nodes, the smallest structure whose relaxation gathers by index."""
    structure = structure_from_dict(sphere(16))
    assert structure.n_nodes >= relax_kernel._GATHER_NODES
    return structure


@pytest.mark.parametrize("count", [1, 3], ids=["one-shape loop", "batched loop"])
def test_large_structures_gather_cable_ends_as_the_incidence_product_does(sphere16, monkeypatch, count):
    """From relax_kernel._GATHER_NODES nodes on, the relaxation takes its cable vectors by index
    instead of the incidence product: the same differences, so the same shapes to the bit."""
    structure = sphere16
    lengths = random_actuations(structure, count, seed=2)
    settings = RelaxSettings(polish=False, max_iterations=60)
    gathered = relax(structure, lengths, settings=settings)
    monkeypatch.setattr(relax_kernel, "_GATHER_NODES", 10**9)  # every structure by the product
    relax_kernel._constants.cache_clear()
    try:
        product = relax(structure, lengths, settings=settings)
    finally:
        relax_kernel._constants.cache_clear()
    assert np.array_equal(gathered.positions, product.positions)
    assert gathered.iterations.tolist() == product.iterations.tolist()


def test_plain_relaxation_agrees_with_polished(twelve_rod):
    lengths = random_actuations(twelve_rod, 3, seed=9)
    plain = relax(twelve_rod, lengths, settings=RelaxSettings(polish=False, tol=1e-8))
    polished = relax(twelve_rod, lengths)
    assert_equilibrium(twelve_rod, plain, tol=1e-8)
    assert plain.ke_resets.min() > 0
    assert np.allclose(plain.cable_lengths, polished.cable_lengths, atol=1e-8)


def rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_rigid_motion_invariance(six_rod):
    lengths = random_actuations(six_rod, 2, seed=11)
    moved = six_rod.positions @ rotation(1).T + np.array([1.0, -2.0, 0.5])
    a = relax(six_rod, lengths)
    b = relax(six_rod, lengths, start=moved)
    assert np.allclose(a.cable_lengths, b.cable_lengths, atol=1e-8)
    assert np.allclose(a.energy, b.energy, rtol=1e-9)


def test_node_relabelling_invariance(six_rod_dict, six_rod):
    perm = np.random.default_rng(2).permutation(12)  # new index of old node i is perm[i]
    moved = dict(six_rod_dict)
    nodes = [None] * 12
    for old, node in enumerate(six_rod_dict["nodes"]):
        nodes[perm[old]] = node
    moved["nodes"] = nodes
    moved["rods"] = [{"nodes": [int(perm[a]) for a in r["nodes"]]} for r in six_rod_dict["rods"]]
    moved["cables"] = [[int(perm[a]), int(perm[b])] for a, b in six_rod_dict["cables"]]
    moved["faces"] = [{"nodes": [int(perm[n]) for n in f["nodes"]], "kind": f["kind"]}
                      for f in six_rod_dict["faces"]]  # fmt: skip
    relabelled = structure_from_dict(moved)
    lengths = random_actuations(six_rod, 2, seed=4)
    a, b = relax(six_rod, lengths), relax(relabelled, lengths)
    assert np.allclose(a.cable_lengths, b.cable_lengths, atol=1e-8)
    # the same shape up to rigid motion: node i here is node perm[i] there
    radius_a = np.linalg.norm(a.positions - a.positions.mean(1, keepdims=True), axis=2)
    radius_b = np.linalg.norm(b.positions - b.positions.mean(1, keepdims=True), axis=2)
    assert np.allclose(radius_a, radius_b[:, perm], atol=1e-7)


def test_six_rod_neutral_is_the_regular_shape(six_rod):
    # Closed form: every cable has length L·sqrt(3/8); each cord stretches (ℓ - d)/2 - l0.
    cable = 0.65 * np.sqrt(3 / 8)
    start = six_rod.positions + np.random.default_rng(0).normal(scale=0.01, size=(12, 3))
    result = relax(six_rod, start=start)
    assert result.status == ["converged"]
    assert np.allclose(result.cable_lengths, cable, atol=1e-8)
    assert np.allclose(result.tensions, 1193 * ((cable - 0.30) / 2 - 0.038), atol=1e-5)
    assert np.isclose(result.energy[0], 24 * 2 * 0.5 * 1193 * ((cable - 0.30) / 2 - 0.038) ** 2)


def test_twelve_rod_neutral_keeps_its_mirror_symmetries(twelve_rod, twelve_neutral):
    assert twelve_neutral.status == ["converged"]
    lengths = twelve_neutral.cable_lengths[0]
    mirror = np.array(twelve_rod.mirror)
    for c, (i, j) in enumerate(twelve_rod.cables):
        assert np.isclose(lengths[twelve_rod.cable_index(mirror[i], mirror[j])], lengths[c], atol=1e-9)
    # the three coordinate mirrors of the start shape all hold for the relaxed shape
    x = twelve_neutral.positions[0] - twelve_neutral.positions[0].mean(0)
    for axis in range(3):
        flipped = x.copy()
        flipped[:, axis] *= -1
        distances = np.linalg.norm(flipped[:, None] - x[None], axis=2).min(axis=1)
        assert distances.max() < 1e-6


def independent_equilibrium(structure, lengths):
    """Minimise the potential energy with rods parametrised by centre and direction (scipy)."""
    from scipy.optimize import minimize

    rods, n = structure.rods, structure.n_rods
    start = structure.positions

    def unpack(z):
        centres = z[: 3 * n].reshape(n, 3)
        theta, phi = z[3 * n : 4 * n], z[4 * n :]
        axes = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
        x = np.zeros((structure.n_nodes, 3))
        x[rods[:, 0]] = centres - 0.5 * structure.rod_lengths[:, None] * axes
        x[rods[:, 1]] = centres + 0.5 * structure.rod_lengths[:, None] * axes
        return x

    def energy(z):
        x = unpack(z)
        span = np.linalg.norm(x[structure.cables[:, 1]] - x[structure.cables[:, 0]], axis=1)
        stretch = np.maximum((span - lengths) / structure.springs_per_cable - structure.rest_length, 0)
        return float(np.sum(0.5 * structure.springs_per_cable * structure.stiffness * stretch**2))

    axis = start[rods[:, 1]] - start[rods[:, 0]]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    # tilt the parametrisation away from its poles so z-rods are not singular
    z0 = np.concatenate([
        0.5 * (start[rods[:, 0]] + start[rods[:, 1]]).ravel(),
        np.arccos(np.clip(axis[:, 2], -1, 1)),
        np.arctan2(axis[:, 1], axis[:, 0]),
    ])  # fmt: skip
    best = minimize(energy, z0, method="BFGS", options={"gtol": 1e-10, "maxiter": 20000})
    return unpack(best.x), best.fun


def test_agrees_with_independent_energy_minimisation(six_rod):
    rotated = structure_from_dict({**six_rod.source, "nodes": [
        {**node, "position": (np.array(node["position"]) @ rotation(7).T).tolist()}
        for node in six_rod.source["nodes"]]})  # fmt: skip
    lengths = six_rod.d_neutral.copy()
    lengths[[0, 5, 9, 14]] = six_rod.d_min[[0, 5, 9, 14]]
    ours = relax(rotated, lengths)
    x, energy = independent_equilibrium(rotated, lengths)
    spans = np.linalg.norm(x[six_rod.cables[:, 1]] - x[six_rod.cables[:, 0]], axis=1)
    assert np.allclose(ours.cable_lengths[0], spans, atol=2e-5)
    assert np.isclose(ours.energy[0], energy, rtol=1e-6)


def test_broken_cable_is_removed_and_still_prestressed(six_rod):
    result = relax(six_rod, broken=[0])
    assert result.status == ["converged"]
    assert result.tensions[0, 0] == 0
    assert result.min_stiffness[0] > 1.0


def test_two_broken_cables_at_a_node_leave_a_mechanism(six_rod):
    result = relax(six_rod, broken=[0, 1])
    assert result.status == ["mechanism"]
    assert np.all(np.isfinite(result.positions))


def test_jammed_actuator_overrides_the_command(six_rod):
    lengths = six_rod.d_neutral.copy()
    result = relax(six_rod, lengths, jammed={3: 0.25})
    assert result.actuation[0, 3] == 0.25
    expected = relax(six_rod, np.where(np.arange(24) == 3, 0.25, lengths))
    assert np.allclose(result.cable_lengths, expected.cable_lengths, atol=1e-9)


def test_unprestressed_twelve_rod_is_reported_slack(twelve_rod):
    result = relax(twelve_rod, np.full(48, 0.16))
    assert result.status == ["slack"]
    assert not result.converged[0]
    assert np.all(result.tensions == 0)


def test_some_slack_cables_are_allowed(six_rod):
    lengths = np.full(24, 0.20)
    lengths[:4] = 0.30
    result = relax(six_rod, lengths)
    assert result.status[0] in ("converged", "mechanism")
    assert np.all(result.tensions >= 0)


def test_float32_agrees_with_float64(twelve_rod):
    lengths = random_actuations(twelve_rod, 2, seed=8)
    single = relax(twelve_rod, lengths, settings=RelaxSettings(dtype="float32", tol=1e-3, polish=False))
    double = relax(twelve_rod, lengths)
    assert single.status == ["converged", "converged"]
    assert np.allclose(single.cable_lengths, double.cable_lengths, atol=1e-5)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"lengths": np.full(23, 0.3)}, "expected 24 cable lengths"),
        ({"lengths": np.full(24, np.nan)}, "finite"),
        ({"lengths": np.full(24, -0.1)}, "negative"),
        ({"broken": [24]}, "out of range"),
        ({"start": np.full((12, 3), np.inf)}, "finite"),
        ({"start": np.zeros((12, 3))}, "coincide"),
        ({"settings": RelaxSettings(tol=-1.0)}, "positive"),
    ],
)
def test_bad_inputs_are_clear_errors(six_rod, kwargs, message):
    with pytest.raises(RelaxInputError, match=message):
        relax(six_rod, **kwargs)


def test_warm_start_needs_fewer_iterations(six_rod, six_neutral):
    lengths = random_actuations(six_rod, 1, seed=1)
    cold = relax(six_rod, lengths, settings=RelaxSettings(polish=False))
    first = relax(six_rod, lengths, settings=RelaxSettings(polish=False))
    warm = relax(six_rod, lengths * 1.0 + 1e-3, start=first.positions[0], settings=RelaxSettings(polish=False))
    assert warm.iterations[0] < cold.iterations[0]


def test_lagrangian_hessian_matches_finite_differences(twelve_rod):
    from tensegrity_roll.onboard.physics import mechanics, newton

    lengths = random_actuations(twelve_rod, 2, seed=12)
    result = relax(twelve_rod, lengths)
    kernel = mechanics.kernel_for(twelve_rod, np.zeros(48, dtype=bool), False)
    x = result.positions[:, kernel.order]
    slack = lengths + kernel.rest
    lam = np.random.default_rng(0).normal(size=(2, 12))

    def gradient(y):  # ∇ℒ = −F(y) − Jᵀλ, flattened
        forces = mechanics.node_forces(kernel, y, mechanics.cable_state(kernel, y, slack))
        return -forces.reshape(2, -1) - np.einsum("brk,br->bk", newton.constraint_jacobian(kernel, y), lam)

    direction = np.random.default_rng(1).normal(size=x.shape)
    step = 1e-6
    numeric = (gradient(x + step * direction) - gradient(x - step * direction)) / (2 * step)
    analytic = np.einsum("bij,bj->bi", newton.lagrangian_hessian(kernel, x, slack, lam), direction.reshape(2, -1))
    assert np.allclose(analytic, numeric, rtol=1e-5, atol=1e-4)


def test_rod_contact_keeps_rods_apart_only_when_switched_on(twelve_rod):
    from tensegrity_roll.onboard.physics.contact import ContactModel

    lengths = twelve_rod.d_neutral.copy()
    lengths[:8] = 0.08
    model = ContactModel.for_rods(12, twelve_rod.rod_diameter)
    gaps = {}
    for on in (False, True):
        result = relax(twelve_rod, lengths, settings=RelaxSettings(rod_contact=on))
        assert result.status == ["converged"]
        gaps[on] = model.distances(result.positions[0][twelve_rod.rods.reshape(-1)][None])[0].min()
    assert gaps[False] < 1e-3 < 0.85 * twelve_rod.rod_diameter < gaps[True]
