"""Host-side timing documented in docs/hal-protocol.md: STALE_FEEDBACK and HEARTBEAT_LOST after a
board falls silent (measured on the simulated clock), and the IMU's time base across its wrap."""

from __future__ import annotations

import numpy as np
import pytest
from tensegrity_roll.hal.backends.serial_backend import IMU_WRAP, SerialImu
from tensegrity_roll.hal.rig import make_rig
from tensegrity_roll.hal.wire import serial_protocol as sp
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot

PERIOD = 0.02


@pytest.mark.parametrize("kind", ["can-virtual", "serial-pty"])
def test_silence_is_detected_within_a_period_of_the_documented_thresholds(kind, six_rod):
    rig = make_rig(kind, SimulatedRobot(six_rod))
    try:
        for _ in range(20):
            rig.actuators.command(six_rod.d_neutral)
            rig.actuators.read()
            rig.advance(PERIOD)
        last_frame = rig.robot.time  # the devices published at the end of the last advance
        last_beat = rig.devices[0].last_heartbeat
        rig.devices[0].silent = True
        for _ in range(25):
            rig.actuators.read()
            rig.advance(PERIOD)
        raised = {r.name: r.time for r in rig.actuators.faults.log if r.event == "raised"}
    finally:
        rig.close()
    stale, lost = raised["STALE_FEEDBACK"] - last_frame, raised["HEARTBEAT_LOST"] - last_beat
    print(f"{kind}: STALE_FEEDBACK after {stale * 1e3:.0f} ms, HEARTBEAT_LOST after {lost * 1e3:.0f} ms")
    assert 0.06 - 1e-9 <= stale <= 0.06 + PERIOD + 1e-9
    assert 0.3 - 1e-9 <= lost <= 0.3 + PERIOD + 1e-9


def test_imu_time_is_unwrapped_past_the_device_clock_wrap():
    imu = SerialImu("loop://")
    try:
        for seq, t in enumerate([IMU_WRAP - 0.010, IMU_WRAP - 0.005, 0.0, 0.005]):
            imu.link.write(sp.encode_imu(seq, t, np.zeros(3), np.zeros(3)))
        times = [s.time for s in imu.samples()]
    finally:
        imu.close()
    assert np.allclose(np.diff(times), 0.005, atol=2e-6) and times[-1] > IMU_WRAP
