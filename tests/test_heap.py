"""glibc's malloc thresholds, set once for the solver's batch arrays (onboard.physics.heap)."""

from __future__ import annotations

import platform
import sys

from tensegrity_roll.onboard.physics import heap


def test_a_threshold_given_in_the_environment_wins(monkeypatch):
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "131072")
    assert heap.keep_heap() is False


def test_the_thresholds_are_set_on_glibc_and_left_alone_elsewhere(monkeypatch):
    for name in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES"):
        monkeypatch.delenv(name, raising=False)
    glibc = sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"
    assert heap.keep_heap() is glibc
