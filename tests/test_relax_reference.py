"""Same answers as before the speed work: cable lengths within 1e-9 m of those stored from a586104."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).with_name("data")))
from relax_cases import REFERENCE, solve_all


@pytest.fixture(scope="module")
def now():
    return solve_all()


@pytest.mark.parametrize("case", sorted({k.rsplit("/", 1)[0] for k in np.load(REFERENCE).files}))
def test_cable_lengths_match_the_stored_reference(case, now):
    stored = np.load(REFERENCE)
    assert list(now[f"{case}/status"]) == list(stored[f"{case}/status"])
    assert np.abs(now[f"{case}/cable_lengths"] - stored[f"{case}/cable_lengths"]).max() <= 1e-9
