"""The robot path in separate processes: `tensegrity emulate` and `tensegrity run` over a pty and
over udp_multicast (each test on a channel of its own), device faults mid-run, exit statuses.

Synchronised on events only: the emulator's --info file, the run's progress lines, process exits.
Latencies are measured (tools/robot_path.py prints them) but not asserted: the machine is shared.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from tensegrity_roll.hal.emulators.realtime import EXIT_STATUS
from tensegrity_roll.onboard.app import exit_codes
from tensegrity_roll.onboard.app.named import find, shipped
from tensegrity_roll.onboard.app.run_config import load_run_config
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.tools import robot_path

CLI = [sys.executable, "-m", "tensegrity_roll.onboard"]


def test_shipped_run_configs_and_scenes_are_found_by_name():
    assert {"six-rod-serial", "six-rod-can", "twelve-rod-serial", "twelve-rod-can"} <= set(shipped("config"))
    for name in shipped("config"):
        config = load_run_config(name)
        assert config.start is None and config.bus.imu_port  # the base comes from the IMU at rest
        assert config.structure.name == name.rsplit("-", 1)[0] and config.bus.kind == name.rsplit("-", 1)[1]
    assert find("scene", "six-rod-cable-break").name == "six-rod-cable-break.yaml"
    with pytest.raises(TensegrityError, match=r"shipped: .*six-rod-serial"):
        find("config", "no-such-robot")


def test_run_help_prints_the_exit_status_table():
    out = subprocess.run([*CLI, "run", "--help"], capture_output=True, text=True, timeout=60).stdout
    for code, _meaning in exit_codes.TABLE:
        assert f"  {code:3d}  " in out


@pytest.mark.parametrize("robot, bus", [("twelve-rod", "serial"), ("six-rod", "can")])
def test_emulate_and_run_roll_as_two_processes(tmp_path, robot, bus):
    # 6 attempts for 5 steps: on a loaded machine a stall can cost an attempt (the twelve-rod on
    # udp_multicast, 16 boards and ~3 200 frames/s through Python, loses several: not tested here)
    result = robot_path.nominal(tmp_path, robot, bus, steps=6)
    assert result["status"] == exit_codes.OK and result["outcome"] == "steps done", result
    assert result["steps"] >= 5, result


@pytest.mark.parametrize("bus, faults", [("serial", {"LINK_LOST", "IMU_LOST"}),  # the ports answer EIO
                                         ("can", {"IMU_LOST", "STALE_FEEDBACK", "HEARTBEAT_LOST"})])  # fmt: skip
def test_a_killed_emulator_ends_the_run_in_a_named_fault(tmp_path, bus, faults):
    result = robot_path.killed(tmp_path, "six-rod", bus)
    assert result["fault"] in faults and result["status"] == exit_codes.DEVICE_FAULT
    assert result["outcome"].startswith("fault") and not result["traceback"]


def test_sigterm_ends_a_run_with_its_summary(tmp_path):
    result = robot_path.terminated(tmp_path, "six-rod", "serial")
    assert result["status"] == exit_codes.SIGTERM and result["outcome"] == "stopped" and not result["traceback"]


def test_emulate_refuses_bad_input_in_one_line(tmp_path):
    for flags, words in ((["--inject", "cable_break:0-4"], "LANDINGS"), (["--inject", "melt@1"], "kind must be"),
                         (["--config", "no-such-config"], "shipped:")):  # fmt: skip
        process = subprocess.run([*CLI, "emulate", *flags], capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert process.returncode == exit_codes.USAGE and words in process.stderr
        assert "Traceback" not in process.stderr and len(process.stderr.strip().splitlines()) == 1


def test_an_emulator_that_vanishes_takes_its_port_paths_with_it(tmp_path):
    """`--inject exit`: the process ends at once (status 70), and its ports' paths are gone, as an
    unplugged device's are — a link left behind would lead the next `run` or `hw` to a pty number
    the system has given to another process."""
    config = robot_path.scenario_config("six-rod", "serial", tmp_path, 1)
    process = subprocess.run([*CLI, "emulate", "--config", str(config), "--inject", "exit@0"],
                             capture_output=True, text=True, timeout=120)  # fmt: skip
    assert process.returncode == EXIT_STATUS, process.stderr
    assert "emulate: injected exit" in process.stdout
    assert not (tmp_path / "imu").is_symlink() and not (tmp_path / "board").is_symlink()


def test_a_stopped_emulator_is_stale_feedback_held_then_the_run_goes_on(tmp_path):
    result = robot_path.stalled(tmp_path, "six-rod", "serial", seconds=1.0)
    assert result["stale_in_stall"] and result["holds_in_fault"] > 0
    assert result["false_jam_or_break"] == 0
    assert result["status"] == exit_codes.OK and result["steps"] >= 2


def test_a_child_whose_output_ends_before_it_exits_ends_the_wait_at_once():
    """The output's end is read while the process still runs (it closed stdout, it has not
    exited): the wait ends there, with what it saw, instead of waiting out its timeout."""
    code = "import os, signal; print('one', flush=True); os.close(1); signal.pause()"  # alive until stopped
    child = robot_path.Child([sys.executable, "-c", code], "stdout")
    try:
        with pytest.raises(RuntimeError, match=r"output ended \(status None\).*'one'"):
            child.wait_for(lambda line: line == "two", timeout=120.0)  # a regression fails in 2 min, not 10
        with pytest.raises(RuntimeError, match="output ended"):  # and every later wait at once
            child.wait_for(lambda line: True, timeout=120.0)
    finally:
        child.stop()


def test_a_failed_wait_names_the_other_process_of_the_pair():
    """When the run's output ends, the message also says how the emulator beside it stands (a
    run that lost its IMU names the emulator that stopped)."""
    code = "import os, signal, sys; print(sys.argv[1], flush=True); os.close(1); signal.pause()"
    run, emulator = (robot_path.Child([sys.executable, "-c", code, word], "stdout") for word in ("ran", "emulated"))
    run.peer, emulator.peer = emulator, run
    try:
        emulator.wait_for(lambda line: line == "emulated", timeout=120.0)
        with pytest.raises(RuntimeError, match=r"'ran'.*the other process \(status None\).*'emulated'"):
            run.wait_for(lambda line: line == "never", timeout=120.0)
    finally:
        run.stop()
        emulator.stop()


def test_a_cable_broken_in_the_emulator_is_detected_and_the_run_replans(tmp_path):
    result = robot_path.cable_break(tmp_path, "six-rod", "can", "0-4")
    assert result["broken"] == ["0-4"] and result["recomputes"] >= 1
    assert result["status"] == exit_codes.OK and result["steps"] >= 2


def test_bench_ends_on_sigterm_with_its_summary(tmp_path):
    process = subprocess.Popen([*CLI, "bench", "--steps", "10", "--out", str(tmp_path), "--no-plot"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert process.stdout.readline().startswith("bench:")
        assert process.stdout.readline().startswith("step")  # rolling
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == exit_codes.SIGTERM and "stopped by SIGTERM after " in out and "Traceback" not in err
    log = next(tmp_path.glob("run-*.jsonl")).read_text().splitlines()
    assert json.loads(log[-1])["event"] == "summary"


def test_landing_latency_pairs_each_world_rest_with_the_runs_landing_line():
    emulator = [(1.0, "emulate: landed on [0, 10, 5] at rest since 4.170 s (monotonic 104.170)"),
                (2.0, "emulate: landed on [1, 7, 10] at rest since 8.190 s (monotonic 108.190)"),
                (3.0, "emulate: injected cable_break 0-4 at 9.000 s, 2 landings")]  # fmt: skip
    run = [(104.3, "run: step 1: landed on closed [0, 10, 5] at (+0.256, -0.069) m"),
           (108.1, "run: step 2: landed on closed [1, 7, 10] at (+0.444, +0.119) m"),
           (109.0, "run: step 3: landed on open [2, 9, 4] at (+1.1, +0.2) m")]  # fmt: skip
    assert robot_path.landing_latencies(run, emulator) == [0.13, -0.09]


def test_a_second_emulator_on_the_same_ports_is_refused_and_the_first_keeps_them(tmp_path):
    """The ports' links are locked by the emulator serving them: a second one on the same config
    says who holds them (status 2, one line) and leaves the first one's links as they were."""
    from tensegrity_roll.hal.emulators.realtime import _Pty

    config = robot_path.scenario_config("six-rod", "serial", tmp_path, 1)
    first = _Pty(str(tmp_path / "imu"))  # this process serves the IMU port
    try:
        process = subprocess.run([*CLI, "emulate", "--config", str(config)], capture_output=True, text=True,
                                 timeout=120)  # fmt: skip
        assert process.returncode == exit_codes.USAGE, process.stderr
        assert f"ports in use by pid {os.getpid()}: {tmp_path / 'imu'}" in process.stderr
        assert len(process.stderr.strip().splitlines()) == 1 and "Traceback" not in process.stderr
        assert os.readlink(tmp_path / "imu") == first.path and not Path(tmp_path / "board").exists()
    finally:
        first.close()
    assert not (tmp_path / "imu").exists() and not (tmp_path / ".imu.pid").exists()


def test_a_port_lock_whose_process_is_gone_is_taken_over(tmp_path):
    from tensegrity_roll.hal.emulators.realtime import PortLock

    holder = subprocess.Popen([sys.executable, "-c", "import sys, pathlib\n"
                               "from tensegrity_roll.hal.emulators.realtime import PortLock\n"
                               f"PortLock(pathlib.Path({str(tmp_path / 'imu')!r})).claim()\n"
                               "print('locked', flush=True)\nsys.stdin.read()\n"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert holder.stdout.readline() == "locked\n"
        lock = PortLock(tmp_path / "imu")
        with pytest.raises(TensegrityError, match=f"ports in use by pid {holder.pid}"):
            lock.claim()
    finally:
        holder.kill()
        holder.wait(timeout=60)
    assert lock.holder() == holder.pid  # its file is still there, its lock went with it
    lock.claim()
    assert lock.holder() == os.getpid()
    lock.release()
    assert not lock.path.exists()


def test_ctrl_c_ends_an_emulator_cleanly_with_status_0_as_the_readme_says(tmp_path):
    config = robot_path.scenario_config("six-rod", "serial", tmp_path, 1)
    child = subprocess.Popen([*CLI, "emulate", "--config", str(config)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert child.stdout.readline().startswith("emulate: ready ")  # its ports exist
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        child.kill()
        child.wait(timeout=60)
    assert child.returncode == 0 and out.startswith("emulate: stopped after ") and "Traceback" not in err
    assert not (tmp_path / "imu").exists() and not (tmp_path / "board").exists()
    readme = " ".join((Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8").split())
    assert "`emulate` (whose way to end is SIGINT or SIGTERM) closes its ports, removes their paths and exits 0" \
        in readme
