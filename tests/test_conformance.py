"""The conformance suite (docs/hal-protocol.md) against the package's emulated boards, and against
boards that break the protocol, to show that it can fail."""

from __future__ import annotations

import pytest
from tensegrity_roll.hal.conformance.suite import Session, check_startup, check_watchdog, run_suite
from tensegrity_roll.hal.conformance.targets import open_target
from tensegrity_roll.hal.emulators.board import BoardLogic


@pytest.mark.parametrize("bus", ["can", "serial"])
def test_emulated_boards_conform(bus, six_rod):
    target = open_target(bus, six_rod, emulated=True)
    try:
        results = run_suite(target.wire, target.pacer)
    finally:
        target.close()
    failed = [(r.name, text) for r in results for ok, text in r.expectations if not ok]
    assert failed == []
    assert [r.name for r in results] == ["start-up", "limits refused", "tracking", "watchdog", "e-stop and clear",
                                         "counters", "malformed frames"]  # fmt: skip
    assert sum(len(r.expectations) for r in results) > 40


def test_a_board_of_another_version_fails_start_up(six_rod):
    target = open_target("can", six_rod, emulated=True, emulator_version=1)
    try:
        results = run_suite(target.wire, target.pacer)
    finally:
        target.close()
    assert len(results) == 1 and not results[0].passed  # start-up failed: nothing else is run
    assert [text for ok, text in results[0].expectations if not ok] == ["heartbeat version 1 is 2"]


def test_a_board_without_a_watchdog_fails_the_watchdog_check(six_rod, monkeypatch):
    monkeypatch.setattr(BoardLogic, "tick", lambda self, now: None)
    target = open_target("can", six_rod, emulated=True)
    try:
        session = Session(target.wire, target.pacer)
        assert check_startup(session).passed
        target.wire.send_limits(session.window())
        result = check_watchdog(session)
    finally:
        target.close()
    failed = [text for ok, text in result.expectations if not ok]
    assert "silence while TRACKING gives HOLDING" in failed
