"""glibc's malloc thresholds, set once for the solver's batch arrays (onboard.physics.heap)."""

from __future__ import annotations

import platform
import sys

from tensegrity_roll.onboard.physics import heap


def test_a_threshold_given_in_the_environment_wins(monkeypatch):
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "131072")
    assert heap.keep_heap() is False


def test_a_malloc_tunable_wins_and_another_tunable_does_not(monkeypatch):
    for name in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.malloc.trim_threshold=131072")
    assert heap.keep_heap() is False
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.cpu.hwcaps=-AVX2")
    assert heap.keep_heap() is (sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc")


def test_the_thresholds_are_set_on_glibc_and_left_alone_elsewhere(monkeypatch):
    for name in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES"):
        monkeypatch.delenv(name, raising=False)
    glibc = sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"
    assert heap.keep_heap() is glibc
