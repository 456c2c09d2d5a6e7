"""HAL backends end to end: virtual CAN and a pty with emulated devices, safety and faults."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import can
import numpy as np
import pytest
from tensegrity_roll.hal.interfaces import HalError, Lifecycle
from tensegrity_roll.hal.rig import make_rig
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(params=["sim", "can-virtual", "serial-pty"])
def rig(request, twelve_rod):
    made = make_rig(request.param, SimulatedRobot(twelve_rod))
    yield made
    made.close()


def run_for(rig, seconds, command=None):
    for _ in range(round(seconds / 0.02)):
        if command is not None:
            rig.actuators.command(command)
        rig.actuators.read()
        rig.advance(0.02)


def test_commands_reach_the_robot_and_feedback_comes_back(rig, twelve_rod):
    target = twelve_rod.d_neutral.copy()
    target[:4] = 0.09
    run_for(rig, 1.5, target)
    assert np.allclose(rig.actuators.lengths()[:4], 0.09, atol=2e-4)
    assert np.allclose(rig.robot.lengths, target, atol=1e-4)
    tensions = rig.actuators.tensions()
    assert np.all(tensions >= 0) and tensions.max() > 5
    assert rig.refused_commands == [] and not rig.actuators.faults.active


def test_targets_are_clamped_and_rate_limited(rig, twelve_rod):
    result = rig.actuators.command({0: 0.5, 1: -1.0})
    assert result.sent[0] <= twelve_rod.d_max[0] and result.sent[1] >= twelve_rod.d_min[1]
    assert set(result.clamped) == {0, 1}
    run_for(rig, 0.02)
    before = rig.actuators.lengths()[0]
    result = rig.actuators.command({0: 0.08})
    assert abs(result.sent[0] - before) <= 0.05 * 0.02 + 1e-9  # max_speed × one cycle
    run_for(rig, 3.0, {0: 0.5})
    assert rig.refused_commands == []  # the device never saw a length outside its limits


def test_estop_latches_until_cleared(rig, twelve_rod):
    run_for(rig, 0.1, twelve_rod.d_neutral)
    rig.actuators.estop()
    run_for(rig, 0.04)
    assert rig.actuators.command({0: 0.09}).refused
    lengths = rig.robot.lengths.copy()
    run_for(rig, 0.5)
    assert np.allclose(rig.robot.lengths, lengths)  # nothing moves
    assert rig.actuators.clear_fault("ESTOP")
    run_for(rig, 0.1)
    assert not rig.actuators.command({0: 0.11}).refused


def test_not_active_refuses_and_shutdown_is_idempotent(twelve_rod):
    rig = make_rig("sim", SimulatedRobot(twelve_rod))
    rig.actuators.deactivate()
    assert rig.actuators.state is Lifecycle.INACTIVE and rig.actuators.command({0: 0.1}).refused
    rig.actuators.shutdown()
    rig.actuators.shutdown()
    assert rig.actuators.state is Lifecycle.FINALIZED
    with pytest.raises(HalError, match="cannot activate"):
        rig.actuators.activate()


@pytest.mark.parametrize("kind", ["can-virtual", "serial-pty"])
def test_device_watchdog_holds_when_commands_stop(kind, twelve_rod):
    rig = make_rig(kind, SimulatedRobot(twelve_rod))
    try:
        target = twelve_rod.d_neutral.copy()
        target[:3] = 0.08
        run_for(rig, 0.2, target)
        run_for(rig, 0.3)  # reads only: no SETPOINT for 0.3 s
        held = rig.robot.lengths.copy()
        assert np.allclose(rig.robot.targets, held)
        assert "WATCHDOG" in rig.actuators.faults.active
        assert rig.actuators.command(target).refused
    finally:
        rig.close()


@pytest.mark.parametrize("kind", ["can-virtual", "serial-pty"])
def test_silent_device_gives_stale_feedback_and_heartbeat_loss(kind, twelve_rod):
    rig = make_rig(kind, SimulatedRobot(twelve_rod))
    try:
        run_for(rig, 0.3, twelve_rod.d_neutral)
        rig.devices[0].silent = True
        run_for(rig, 0.5, twelve_rod.d_neutral)
        assert {"STALE_FEEDBACK", "HEARTBEAT_LOST"} <= set(rig.actuators.faults.active)
        assert any(r.name == "STALE_FEEDBACK" and r.event == "raised" for r in rig.actuators.faults.log)
    finally:
        rig.close()


def test_can_error_frames_raise_bus_off_and_lost_frames_are_counted(twelve_rod):
    rig = make_rig("can-virtual", SimulatedRobot(twelve_rod))
    try:
        rig.devices[0].drop_rate = 0.2
        run_for(rig, 0.5, twelve_rod.d_neutral)
        assert rig.actuators.stats.counter_gaps > 0
        rig.devices[0].drop_rate, rig.devices[0].error_frame_rate = 0.0, 1.0
        run_for(rig, 0.2, twelve_rod.d_neutral)
        assert rig.actuators.stats.error_frames >= 50 and "BUS_OFF" in rig.actuators.faults.active
    finally:
        rig.close()


def test_can_device_refuses_and_logs_out_of_limit_commands(twelve_rod):
    rig = make_rig("can-virtual", SimulatedRobot(twelve_rod))
    try:
        rogue = can.Bus(interface="virtual", channel=rig.actuators.channel)
        rogue.send(can.Message(arbitration_id=cp.arbitration_id(1, cp.SETPOINT), is_extended_id=False,
                               data=cp.encode_setpoint(1, cp.MODE_TRACK, [0.5, None, None])), timeout=0.1)  # fmt: skip
        rogue.send(can.Message(arbitration_id=cp.arbitration_id(1, cp.SETPOINT), is_extended_id=False,
                               data=b"\x01"), timeout=0.1)  # fmt: skip
        run_for(rig, 0.04)
        rogue.shutdown()
        assert [(cable, value) for _, cable, value in rig.refused_commands] == [(0, 0.5)]
        assert rig.devices[0].decode_errors == 1
        assert rig.robot.targets[0] != 0.5
    finally:
        rig.close()


def test_serial_link_survives_corrupted_bytes(twelve_rod):
    rig = make_rig("serial-pty", SimulatedRobot(twelve_rod))
    try:
        for device in rig.devices:
            device.corrupt_rate = 0.3
        target = twelve_rod.d_neutral.copy()
        target[5] = 0.1
        run_for(rig, 1.0, target)
        assert rig.actuators.link.decoder.crc_errors + rig.actuators.link.decoder.framing_errors > 0
        assert abs(rig.actuators.lengths()[5] - 0.1) < 1e-3
        samples = rig.imu.samples()
        run_for(rig, 0.1)
        samples = rig.imu.samples()
        assert samples and np.linalg.norm(samples[-1].accel) == pytest.approx(9.81, abs=0.5)
    finally:
        rig.close()


def test_sigterm_leaves_the_actuators_holding(tmp_path):
    script = tmp_path / "hold.py"
    script.write_text(textwrap.dedent(f"""
        import sys, threading
        sys.path.insert(0, {str(ROOT)!r})
        from tensegrity_roll.hal.rig import make_rig
        from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
        from tensegrity_roll.hal.interfaces import install_signal_handlers
        from tensegrity_roll.onboard.model.robot_files import load_robot
        rig = make_rig("sim", SimulatedRobot(load_robot("six-rod")))
        install_signal_handlers(rig.actuators)
        rig.actuators.command({{0: 0.2}})
        try:
            print("ready", flush=True)  # inside the try: a SIGTERM right after "ready" still runs the finally
            threading.Event().wait(30)  # until the SIGTERM
        finally:
            print("state", rig.actuators.state.value, "holding", bool((rig.robot.targets == rig.robot.lengths).all()),
                  flush=True)
    """))
    process = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "ready"
    process.terminate()
    out, _ = process.communicate(timeout=20)
    assert "state finalized holding True" in out and process.returncode == 143


@pytest.mark.parametrize("kind", ["can-virtual", "serial-pty"])
def test_activation_without_feedback_is_refused(kind, twelve_rod, monkeypatch):
    from tensegrity_roll.hal import interfaces

    monkeypatch.setattr(interfaces, "ACTIVATION_WAIT", 0.05)
    robot = SimulatedRobot(twelve_rod)
    monkeypatch.setattr("tensegrity_roll.hal.rig.Rig.advance", lambda self, dt: None)  # the devices never publish
    with pytest.raises(HalError, match="no feedback"):
        make_rig(kind, robot)
    assert np.allclose(robot.targets, twelve_rod.d_neutral)  # nothing was commanded
