"""CAN and serial codecs: round trips, fuzzed decoders, framing resynchronisation, bus load."""

from __future__ import annotations

import contextlib
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.wire import serial_protocol as sp

lengths = st.floats(min_value=0.0, max_value=0.65, allow_nan=False)


@given(st.integers(0, 255), st.lists(st.one_of(st.none(), lengths), min_size=3, max_size=3))
def test_setpoint_round_trip(counter, values):
    decoded = cp.decode_setpoint(cp.encode_setpoint(counter, cp.MODE_TRACK, values))
    assert decoded.counter == counter and decoded.mode == cp.MODE_TRACK
    for sent, got in zip(values, decoded.lengths, strict=True):
        assert (sent is None and got is None) or abs(sent - got) <= cp.LENGTH_LSB / 2 + 1e-12


@given(st.integers(0, 255), st.lists(st.floats(-30, 30, allow_nan=False), min_size=3, max_size=3))
def test_feedback_round_trip(counter, currents):
    decoded = cp.decode_feedback(cp.FEEDBACK_CURRENT, cp.encode_feedback_current(counter, 1, currents))
    assert all(abs(a - b) <= 1e-3 for a, b in zip(currents, decoded.values, strict=True))


def test_heartbeat_and_clear_round_trip():
    beat = cp.decode_heartbeat(cp.encode_heartbeat(7, cp.STATE_HOLDING, cp.ERRORS["WATCHDOG"], 41, 2))
    assert beat.error_names() == ["WATCHDOG"] and beat.temperature == 41 and beat.refused == 2
    assert cp.decode_clear(cp.encode_clear(9, 0x3)) == (9, 3)
    assert cp.decode_estop(cp.encode_estop(5)) == 5
    assert cp.arbitration_id(0, cp.ESTOP) == 0  # e-stop wins every arbitration


@settings(max_examples=300)
@given(st.integers(0, 31), st.binary(max_size=8))
def test_can_decoders_never_crash_on_garbage(command, data):
    decoders = [cp.decode_setpoint, cp.decode_heartbeat, cp.decode_clear, cp.decode_estop,
                lambda d: cp.decode_feedback(cp.FEEDBACK_LENGTH, d),
                lambda d: cp.decode_feedback(cp.FEEDBACK_CURRENT, d)]  # fmt: skip
    for decode in decoders:
        with contextlib.suppress(cp.FrameError):
            decode(data)


def test_out_of_range_length_is_refused_by_the_codec():
    with pytest.raises(ValueError, match="does not fit"):
        cp.encode_setpoint(0, cp.MODE_TRACK, [0.7, None, None])


def test_bus_load_arithmetic():
    assert cp.frame_bits(8, stuffing=False) == 111 and cp.frame_bits(8) == 135
    # 48 spools on 16 boards at 50 Hz, heartbeats at 10 Hz: 28 % without stuffing, 35 % worst case
    assert math.isclose(cp.bus_load(16, 50, 10, stuffing=False), 0.28416)
    assert cp.bus_load(16, 50, 10) < 0.36
    assert cp.bus_load(16, 100, 10) > 0.5  # and why 100 Hz would not do


def test_crc_check_value():
    assert sp.crc16(b"123456789") == 0x29B1


@given(st.binary(max_size=700))
def test_cobs_round_trip(data):
    encoded = sp.cobs_encode(data)
    assert 0 not in encoded and sp.cobs_decode(encoded) == data


def test_decoder_resynchronises_after_garbage_and_counts_errors():
    frame = sp.encode_frame(sp.encode_setpoints(1, 1, [0.1, 0.2]))
    decoder = sp.FrameDecoder()
    bad = bytearray(frame)
    bad[3] ^= 0xFF
    stream = b"\x13\x37garbage" + frame + bytes(bad) + frame[:4] + b"\x00" + frame
    got = decoder.feed(stream[:10]) + decoder.feed(stream[10:])
    assert len(got) == 2 and all(sp.decode_message(p).body["lengths"] == [0.1, 0.2] for p in got)
    assert decoder.crc_errors + decoder.framing_errors >= 2


@settings(max_examples=300)
@given(st.binary(max_size=600))
def test_serial_decoder_survives_garbage_and_resynchronises(data):
    decoder = sp.FrameDecoder()
    for payload in decoder.feed(data):
        with contextlib.suppress(sp.MessageError):
            sp.decode_message(payload)
    good = sp.encode_frame(sp.encode_clear(7, 0x1234))
    assert decoder.feed(good)[-1] == sp.encode_clear(7, 0x1234)  # the next good frame always gets through


def test_message_round_trips():
    import numpy as np

    m = sp.decode_message(sp.encode_feedback(4, 1, [0.1, 0.25], [0.5, -1.25]))
    assert m.body["lengths"] == pytest.approx([0.1, 0.25]) and m.body["currents"] == pytest.approx([0.5, -1.25])
    imu = sp.decode_message(sp.encode_imu(9, 1.25, np.array([0.0, 0.0, 9.81]), np.array([0.1, 0.0, -0.2])))
    assert imu.body["time"] == pytest.approx(1.25) and imu.body["accel"][2] == pytest.approx(9.81, abs=0.01)
    with pytest.raises(sp.MessageError, match="unknown message type"):
        sp.decode_message(b"\x77\x01")
    with pytest.raises(sp.MessageError, match="wrong length"):
        sp.decode_message(sp.encode_clear(1, 2)[:-1])
