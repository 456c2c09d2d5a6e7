"""Numerical stability at the extremes: every case reaches a verified equilibrium or a clear status
within its cap — never a hang, never a NaN."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tensegrity_roll.onboard.model.structure import structure_from_dict
from tensegrity_roll.onboard.physics import mechanics
from tensegrity_roll.onboard.physics import relax_kernel as rk
from tensegrity_roll.onboard.physics.relax import RelaxInputError, RelaxSettings, relax
from tensegrity_roll.tools.robotgen import six_rod as six_rod_document

STATUSES = {"converged", "cap", "slack", "mechanism", "diverged"}


def check_finite(result):
    for name, value in vars(result).items():
        if isinstance(value, np.ndarray) and value.dtype.kind == "f":
            assert np.all(np.isfinite(value)), name
    assert set(result.status) <= STATUSES


def scaled_six_rod(rod_length=0.65, stiffness=1193.0):
    scale = rod_length / 0.65
    document = six_rod_document(rod_length=rod_length, stiffness=stiffness, rest_length=0.038 * scale,
                                d_min=0.20 * scale, d_max=0.30 * scale)
    return structure_from_dict(document)


def retracted(structure, cables=(0, 5, 9, 14)):
    lengths = structure.d_neutral.copy()
    lengths[list(cables)] = structure.d_min[list(cables)]
    return lengths


@pytest.mark.parametrize("stiffness", [1e1, 1e2, 1e4, 1e6])
def test_stiffness_range(stiffness):
    structure = scaled_six_rod(stiffness=stiffness)
    result = relax(structure, retracted(structure))
    check_finite(result)
    assert result.status == ["converged"] and result.residual[0] <= 1e-6
    reference = relax(scaled_six_rod(), retracted(scaled_six_rod()))
    assert np.allclose(result.cable_lengths, reference.cable_lengths, atol=1e-4)  # shape barely depends on k


@pytest.mark.parametrize("rod_length", [0.1, 0.65, 5.0])
def test_rod_length_range(rod_length):
    structure = scaled_six_rod(rod_length=rod_length)
    result = relax(structure, retracted(structure))
    check_finite(result)
    assert result.status == ["converged"]
    assert result.rod_length_error[0] <= 1e-9 * rod_length


@pytest.mark.parametrize("where", ["d_min", "d_max"])
@pytest.mark.parametrize("robot", ["six_rod", "twelve_rod"])
def test_every_actuator_at_a_limit(request, robot, where):
    structure = request.getfixturevalue(robot)
    result = relax(structure, getattr(structure, where))
    check_finite(result)
    expected = "slack" if (robot, where) == ("twelve_rod", "d_max") else "converged"
    assert result.status == [expected]


def test_nearly_slack_and_fully_slack(six_rod):
    # the neutral cable length is 0.398 m; each edge goes slack when d > 0.398 - 2 × 0.038
    nearly = relax(six_rod, np.full(24, 0.3219))
    check_finite(nearly)
    assert nearly.status[0] in ("converged", "mechanism") and nearly.tensions.max() < 1.0
    slack = structure_from_dict({**six_rod.source, "cable_defaults": {**six_rod.source["cable_defaults"],
                                                                     "d_max": 0.4, "d_neutral": 0.4}})  # fmt: skip
    result = relax(slack, np.full(24, 0.4))
    check_finite(result)
    assert result.status == ["slack"] and np.all(result.tensions == 0)


def test_broken_cables_leaving_a_mechanism(six_rod):
    result = relax(six_rod, broken=[0, 1, 2, 3])
    check_finite(result)
    assert result.status[0] in ("mechanism", "slack")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_inputs(six_rod, bad):
    lengths = six_rod.d_neutral.copy()
    lengths[3] = bad
    with pytest.raises(RelaxInputError):
        relax(six_rod, lengths)
    start = six_rod.positions.copy()
    start[2, 1] = bad
    with pytest.raises(RelaxInputError):
        relax(six_rod, start=start)
    with pytest.raises(RelaxInputError):
        relax(six_rod, settings=RelaxSettings(tol=bad))


def test_coincident_rod_ends(six_rod):
    start = six_rod.positions.copy()
    start[1] = start[0]
    with pytest.raises(RelaxInputError, match="coincide"):
        relax(six_rod, start=start)


def test_coincident_non_rod_nodes_still_relax(six_rod):
    start = six_rod.positions.copy()
    start[2] = start[0] + 1e-12  # two ends of different rods at one point
    start[3] = start[2] + (six_rod.positions[3] - six_rod.positions[2])
    result = relax(six_rod, start=start)
    check_finite(result)
    assert result.status[0] in STATUSES


def test_batch_of_ten_thousand(six_rod):
    rng = np.random.default_rng(0)
    lengths = rng.uniform(six_rod.d_min, six_rod.d_max, size=(10_000, 24))
    result = relax(six_rod, lengths)
    check_finite(result)
    assert result.converged.mean() > 0.99
    assert set(result.status) <= {"converged", "mechanism"}


@pytest.mark.parametrize("tol", [1e-12, 1e3])
def test_tiny_and_huge_tolerances(twelve_rod, tol):
    lengths = twelve_rod.d_neutral.copy()
    lengths[:6] = 0.08
    result = relax(twelve_rod, lengths, settings=RelaxSettings(tol=tol, max_iterations=5000))
    check_finite(result)
    assert result.status[0] in ("converged", "cap") and result.iterations[0] <= 5000
    if tol == 1e3:
        assert result.iterations[0] == 0


def test_float32_below_its_precision_stops_with_a_status(six_rod):
    result = relax(six_rod, retracted(six_rod), settings=RelaxSettings(dtype="float32", tol=1e-9, polish=False,
                                                                      max_iterations=20_000))  # fmt: skip
    check_finite(result)
    assert result.status == ["cap"] and result.iterations[0] < 20_000  # stalled, not spun to the cap
    loose = relax(six_rod, retracted(six_rod), settings=RelaxSettings(dtype="float32", tol=1e-3, polish=False))
    assert loose.status == ["converged"]


def test_a_diverging_integration_returns_the_last_finite_shape(six_rod):
    unstable = dataclasses.replace(RelaxSettings(polish=False), mass_factor=0.05)  # below the stability bound
    kernel = mechanics.kernel_for(six_rod, np.zeros(24, dtype=bool), False)
    lengths = retracted(six_rod)[None]
    result = rk.solve(kernel, lengths, six_rod.positions[None].copy(), unstable)
    check_finite(result)
    assert result.status == ["diverged"]
