"""`tensegrity hw`: scan, hold, clear-faults, jog, calibrate against emulated CAN boards running in
real time on a thread (python-can's virtual bus), conformance against the in-process emulators."""

from __future__ import annotations

import json
import re
import threading
import time
import uuid

import numpy as np
import pytest
import yaml
from tensegrity_roll.hal.calibration import load_calibration
from tensegrity_roll.hal.emulators.devices import CanBoardsEmulator
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
from tensegrity_roll.onboard.app.cli import main


class LiveBoards:
    """Emulated boards stepped in real time on a thread (a generous watchdog: a loaded machine
    may stall the thread)."""

    def __init__(self, structure) -> None:
        self.robot = SimulatedRobot(structure)
        self.channel = f"hw-{uuid.uuid4().hex[:8]}"
        self.emulator = CanBoardsEmulator(self.robot, self.channel, watchdog_timeout=2.0)
        self.stop = threading.Event()
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        last = time.monotonic()
        while not self.stop.is_set():
            now = time.monotonic()
            with self.lock:
                self.emulator.service()
                self.robot.advance(min(now - last, 0.05))
                self.emulator.publish()
            last = now
            self.stop.wait(0.02)  # the boards' 50 Hz period, not a synchronisation

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.emulator.close()


@pytest.fixture
def boards(six_rod):
    live = LiveBoards(six_rod)
    yield live
    live.close()


def hw(capsys, boards, *words):
    code = main(["hw", *words, "--hal", "can", "--interface", "virtual", "--channel", boards.channel, "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_scan_sees_every_board_with_its_version_and_state(capsys, boards):
    code, report = hw(capsys, boards, "scan", "--seconds", "1.0")
    assert code == 0 and [b["board"] for b in report["boards"]] == list(range(1, 9))
    assert all(b["present"] and b["version"] == cp.PROTOCOL_VERSION and b["state"] == "idle" for b in report["boards"])
    assert all(b["heartbeat_hz"] > 0 and b["feedback_age_s"] < 2.0 for b in report["boards"])  # a loaded machine


def test_clear_faults_clears_a_latched_estop_and_hold_holds(capsys, boards):
    with boards.lock:
        for board in boards.emulator.boards.values():
            board.estop()
    code, report = hw(capsys, boards, "clear-faults")
    assert code == 0 and all(b["errors_before"] == ["ESTOP"] and b["errors"] == [] for b in report["boards"])
    assert all(b["state"] == "holding" for b in report["boards"])
    code, report = hw(capsys, boards, "hold")
    assert code == 0 and {b["state"] for b in report["boards"]} == {"holding"}


def test_jog_moves_one_cable_within_its_limits(capsys, boards, six_rod):
    cable = six_rod.cable_index(0, 4)
    before = boards.robot.lengths.copy()
    code, report = hw(capsys, boards, "jog", "0-4", "-0.004")
    assert code == 0 and report["reached"] and report["cable"] == cable
    assert abs(boards.robot.lengths[cable] - (before[cable] - 0.004)) < 3e-4
    others = np.delete(np.arange(six_rod.n_cables), cable)
    assert np.allclose(boards.robot.lengths[others], before[others], atol=1e-6)
    code, report = hw(capsys, boards, "jog", "0-4", "0.5")  # far past d_max: clamped
    assert report["clamped_to_limits"] and report["goal_m"] == pytest.approx(six_rod.d_max[cable])
    assert boards.emulator.refused == []  # nothing outside the limits went on the wire


def test_calibration_is_written_and_applied_by_the_hal(capsys, boards, six_rod, tmp_path):
    config = tmp_path / "robot.yaml"
    config.write_text(yaml.safe_dump({"robot": "six-rod", "calibration": "cal.yaml",
                                      "hal": {"kind": "can", "interface": "virtual", "channel": boards.channel}}))
    cable = six_rod.cable_index(0, 4)
    truth = float(boards.robot.lengths[cable]) + 0.003  # the ruler says 3 mm longer than the board
    code = main(["hw", "calibrate", "--config", str(config), "--length", f"0-4={truth}", "--zero-tension",
                 "--seconds", "0.2", "--json"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    report = json.loads(captured.out)
    assert code == 0 and report["file"] == str(tmp_path / "cal.yaml")
    calibration = load_calibration(tmp_path / "cal.yaml", "six-rod", six_rod.n_cables)
    assert calibration.length_offset[cable] == pytest.approx(0.003, abs=2e-5)
    assert np.count_nonzero(calibration.length_offset) == 1 and np.any(calibration.current_zero != 0)
    code = main(["hw", "scan", "--config", str(config), "--seconds", "0.2", "--json"])
    capsys.readouterr()
    code = main(["hw", "jog", "--config", str(config), "0-4", str(truth - 0.006), "--absolute", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["start_m"] == pytest.approx(truth, abs=2e-4)  # the HAL reads through the offset
    assert boards.robot.lengths[cable] == pytest.approx(truth - 0.006 - 0.003, abs=3e-4)  # the wire is offset back


@pytest.mark.parametrize("given", ["--out", "config"])
def test_calibrate_checks_its_file_is_writable_before_it_opens_the_bus(capsys, tmp_path, monkeypatch, given):
    """No boards on the bus: opening it would be a device fault (3); the unwritable file is found first (2)."""
    from tensegrity_roll.hal import interfaces

    monkeypatch.setattr(interfaces, "ACTIVATION_WAIT", 0.05)  # were the bus opened, fail fast
    (tmp_path / "afile").write_text("")
    target = tmp_path / "afile" / "cal.yaml"
    config = tmp_path / "robot.yaml"
    config.write_text(yaml.safe_dump({"robot": "six-rod", "calibration": "afile/cal.yaml", "hal": {
        "kind": "can", "interface": "virtual", "channel": f"nobody-{uuid.uuid4().hex[:8]}"}}))  # fmt: skip
    out = ["--out", str(target)] if given == "--out" else []
    code = main(["hw", "calibrate", "--config", str(config), "--zero-tension", "--seconds", "0.05", *out])
    option = "--out" if given == "--out" else "calibration"
    assert (code, capsys.readouterr().err) == (2, f"tensegrity: error: {option}: cannot write '{target}': "
                                                  f"'{tmp_path / 'afile'}' is a file, not a folder\n")  # fmt: skip


def test_bad_input_is_one_line_and_status_2(capsys):
    assert main(["hw", "jog", "0-1", "0.01", "--hal", "can", "--interface", "virtual", "--channel", "x"]) == 2
    assert "no cable joins nodes 0 and 1" in capsys.readouterr().err
    assert main(["hw", "scan"]) == 2
    assert "--hal can|serial" in capsys.readouterr().err


@pytest.mark.parametrize("bus", ["can", "serial"])
def test_conformance_command_on_the_emulators(capsys, bus):
    assert main(["hw", "conformance", "--emulated", "--hal", bus]) == 0
    out = capsys.readouterr().out
    assert out.count("  pass  ") == 7 and "all checks passed" in out



def test_the_text_output_explains_its_columns_and_names_cables_with_units(capsys, boards, six_rod, tmp_path):
    bus = ["--hal", "can", "--interface", "virtual", "--channel", boards.channel]
    assert main(["hw", "scan", "--seconds", "1.0", *bus]) == 0  # 1 s: the boards' thread starves on a loaded machine
    out = capsys.readouterr().out
    assert "limited: slots whose LIMITS arrived; refused: slot targets refused" in out and "fb age s: seconds" in out
    assert main(["hw", "jog", "0-4", "0.5", *bus]) == 0  # far past d_max: clamped
    out = capsys.readouterr().out
    assert out.startswith("jog cable 0-4: start ") and "clamped_to_limits" not in out and "{" not in out
    assert "requested " in out and "is outside the cable's limits [0.2, 0.3] m" in out and "faults: none" in out
    truth = float(boards.robot.lengths[six_rod.cable_index(0, 4)]) + 0.003
    assert main(["hw", "calibrate", "--length", f"0-4={truth}", "--seconds", "1.0", "--out", str(tmp_path / "c.yaml"),
                 *bus]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert re.search(r"  cable 0-4: length offset \+0\.000000 m -> \+0\.00\d{4} m", out), out
    assert "changes" not in out and "[" not in out


@pytest.mark.parametrize("flags", [["calibrate", "--seconds", "1e9", "--zero-tension"], ["scan", "--seconds", "1e9"],
                                   ["jog", "0-4", "0.001", "--timeout", "1e9"]])  # fmt: skip
def test_listening_and_timeouts_are_bounded(capsys, flags):
    assert main(["hw", *flags, "--hal", "can", "--interface", "virtual", "--channel", "x"]) == 2
    assert "must be positive and at most 600 s, got 1e+09" in capsys.readouterr().err
