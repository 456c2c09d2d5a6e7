"""Very soft equilibria (issue 14): converge, or report `cap` with the reason."""

from __future__ import annotations

import numpy as np
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax


def test_soft_twelve_rod_converges_or_names_the_soft_mode(twelve_rod):
    lengths = np.random.default_rng(0).uniform(0.14, 0.16, (40, twelve_rod.n_cables))[[4, 15, 19, 26, 30, 39, 0, 1]]
    result = relax(twelve_rod, lengths)
    status = np.array(result.status)
    assert set(status) <= {"converged", "mechanism", "cap"}
    assert (status == "cap").any()  # these strings leave near-mechanisms the relaxation cannot finish
    for b in np.nonzero(status == "cap")[0]:
        assert result.reason[b].startswith("stalled at") and "near-mechanism" in result.reason[b]
        assert result.min_stiffness[b] < 1e-3 * twelve_rod.effective_stiffness.max()
        assert result.residual[b] < 2e-5  # far past the 5.5e-5 N where the old guard gave up
    assert all(r == "" for r, s in zip(result.reason, status, strict=True) if s != "cap")


def test_an_iteration_cap_says_so(six_rod):
    lengths = six_rod.d_neutral.copy()
    lengths[:4] = six_rod.d_min[:4]
    result = relax(six_rod, lengths, settings=RelaxSettings(max_iterations=5, polish=False))
    assert result.status == ["cap"] and result.reason == ["iteration cap"]
