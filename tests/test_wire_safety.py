"""What reaches an actuator: the limiter's clamps and refusals, the wire's grid, framing and codecs.

Each test here fails on a realistic defect (a missing clamp, a missing COBS check, rounding past
a limit, a framing that trusts the CRC of a shortened frame, a NaN or an odd key let through).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tensegrity_roll.hal.interfaces import HalError
from tensegrity_roll.hal.rig import make_rig
from tensegrity_roll.hal.safety import MAX_GAP, CommandError, CommandLimiter, quantise_inward
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.wire import serial_protocol as sp
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot


def limiter(d_min=0.20, d_max=0.30, cables=3, speed=0.05):
    return CommandLimiter(np.full(cables, d_min), np.full(cables, d_max), speed)


# limiter -----------------------------------------------------------------------------------------
def test_lower_clamp_holds_at_the_bottom_of_the_range():
    lim = limiter()
    lim.reset(np.full(3, 0.20), 0.0)
    sent, changed = lim.limit({0: -1.0, 1: 0.10}, 0.02)  # the rate limit alone would allow 0.199
    assert sent == {0: 0.20, 1: 0.20} and changed == [0, 1]


def test_upper_clamp_holds_at_the_top_of_the_range():
    lim = limiter()
    lim.reset(np.full(3, 0.30), 0.0)
    sent, _ = lim.limit({2: 5.0}, 0.02)
    assert sent == {2: 0.30}


@pytest.mark.parametrize("bad", [{0: math.nan}, {1: math.inf}, {0: "0.25"}, {-1: 0.25}, {3: 0.25}, {1.0: 0.25},
                                 {"1": 0.25}, {True: 0.25}])  # fmt: skip
def test_limiter_refuses_bad_cables_and_values_and_stores_nothing(bad):
    lim = limiter()
    lim.reset(np.full(3, 0.25), 0.0)
    with pytest.raises(CommandError):
        lim.limit(bad, 0.02)
    assert np.all(lim.last == 0.25) and lim.last_time == 0.0


@pytest.mark.parametrize("now", [math.nan, math.inf, "1.0", None])
def test_limiter_refuses_a_time_that_is_not_a_finite_number(now):
    lim = limiter()
    lim.reset(np.full(3, 0.25), 0.0)
    with pytest.raises(CommandError, match="time"):
        lim.limit({0: 0.26}, now)
    sent, _ = lim.limit({0: 0.30}, 0.02)  # not frozen: the next good call moves as usual
    assert sent[0] == pytest.approx(0.25 + 0.05 * 0.02)


def test_requests_inside_the_limits_and_the_rate_are_sent_unchanged():
    lim = limiter()
    lim.reset(np.full(3, 0.25), 0.0)
    sent, changed = lim.limit({0: 0.2505, 1: 0.2495, 2: 0.25}, 0.02)
    assert sent == {0: 0.2505, 1: 0.2495, 2: 0.25} and changed == []


def test_a_limiter_never_reset_does_not_move_on_its_first_command():
    lim = limiter()
    sent, changed = lim.limit({0: 0.30}, 5.0)
    assert sent == {0: 0.25} and changed == [0]


def test_a_long_gap_does_not_allow_a_jump_across_the_range():
    lim = limiter()
    lim.reset(np.full(3, 0.20), 0.0)
    sent, _ = lim.limit({0: 0.30}, 100.0)
    assert sent[0] == pytest.approx(0.20 + 0.05 * MAX_GAP) and sent[0] < 0.21


@settings(max_examples=200)
@given(st.floats(0.0, 0.6), st.floats(0.0, 0.05), st.floats(-1.0, 2.0))
def test_limits_off_the_grid_are_quantised_inward_and_the_wire_stays_inside(d_min, width, request):
    d_max = d_min + width
    q_min, q_max = quantise_inward(np.array([d_min]), np.array([d_max]))
    if q_min[0] > q_max[0]:  # no grid point inside: the limiter refuses to exist
        with pytest.raises(ValueError):
            CommandLimiter(np.array([d_min]), np.array([d_max]), 0.05)
        return
    lim = CommandLimiter(np.array([d_min]), np.array([d_max]), 1e9)
    lim.reset(np.array([request]), 0.0)
    sent, _ = lim.limit({0: request}, 1.0)
    on_wire = cp.to_counts(sent[0]) * cp.LENGTH_LSB
    tolerance = 1e-11  # m: limits within 1e-6 counts of the grid count as on it (the devices allow 1e-9 m)
    assert d_min - tolerance <= on_wire <= d_max + tolerance


def test_the_reported_example_d_max_0_299996_goes_out_as_0_29999():
    lim = CommandLimiter(np.array([0.2]), np.array([0.299996]), 1e9)
    lim.reset(np.array([0.25]), 0.0)
    sent, _ = lim.limit({0: 0.5}, 0.05)
    assert cp.to_counts(sent[0]) == 29999


@pytest.mark.parametrize("targets", [{1.5: 0.1}, {"2": 0.1}, {-1: 0.1}, {0: math.nan}])
def test_actuators_refuse_odd_keys_and_values_with_a_hal_error(twelve_rod, targets):
    rig = make_rig("sim", SimulatedRobot(twelve_rod))
    try:
        before = rig.robot.targets.copy()
        with pytest.raises(HalError):
            rig.actuators.command(targets)
        assert np.array_equal(rig.robot.targets, before)
    finally:
        rig.close()


# framing -----------------------------------------------------------------------------------------
def test_cobs_round_trips_runs_of_254_and_more_non_zero_bytes():
    for data in (b"\x01" * 254, b"\x02" * 255, b"\x03" * 508 + b"\x00" + b"\x04" * 254, b"\x05" * 253):
        assert sp.cobs_decode(sp.cobs_encode(data)) == data


@pytest.mark.parametrize("data", [b"\x03\x01\x00", b"\x00\x01", b"\x04\x01\x02", b"\x02\x01\x05\x01"])
def test_cobs_decode_refuses_zeros_and_codes_that_run_past_the_data(data):
    with pytest.raises(ValueError, match="COBS"):
        sp.cobs_decode(data)


@settings(max_examples=100)
@given(st.lists(st.tuples(st.integers(1, 600), st.integers(1, 255)), max_size=4))
def test_cobs_round_trips_long_non_zero_runs_between_zeros(runs):
    data = b"\x00".join(bytes([value]) * length for length, value in runs)
    assert sp.cobs_decode(sp.cobs_encode(data)) == data


def test_a_130_length_setpoints_frame_gets_through():
    lengths = [0.1 + 1e-5 * i for i in range(130)]  # 264 bytes of payload, long non-zero runs
    frame = sp.encode_frame(sp.encode_setpoints(3, cp.MODE_TRACK, lengths))
    (payload,) = sp.FrameDecoder().feed(frame)
    assert sp.decode_message(payload).body["lengths"] == pytest.approx(lengths)


def test_a_frame_cut_short_by_one_flipped_bit_is_never_accepted():
    """Frames whose COBS ends `01 00`: flipping bit 0 of that 01 makes it a delimiter."""
    tried = 0
    for mask in range(1 << 16):
        payload = sp.encode_clear(mask & 0xFF, mask)
        frame = bytearray(sp.encode_frame(payload))
        if frame[-2] != 0x01:
            continue
        tried += 1
        frame[-2] ^= 0x01
        decoder = sp.FrameDecoder()
        assert decoder.feed(bytes(frame)) == [], f"shortened frame of {payload.hex()} accepted"
        assert decoder.errors == 1
        assert decoder.feed(sp.encode_frame(payload)) == [payload]  # and the next good frame gets through
    assert tried > 100


# codecs ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("encode", [
    lambda v: cp.encode_setpoint(0, cp.MODE_TRACK, [v, None, None]),
    lambda v: cp.encode_feedback_length(0, 0, [v, 0.1, 0.1]),
    lambda v: cp.encode_feedback_current(0, 0, [v, 0.0, 0.0]),
    lambda v: sp.encode_setpoints(0, cp.MODE_TRACK, [v]),
    lambda v: sp.encode_feedback(0, 0, [v], [0.0]),
    lambda v: sp.encode_feedback(0, 0, [0.1], [v]),
    lambda v: sp.encode_imu(0, 1.0, np.array([v, 0.0, 0.0]), np.zeros(3)),
    lambda v: sp.encode_imu(0, v, np.zeros(3), np.zeros(3)),
])  # fmt: skip
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_encoders_refuse_non_finite_values_with_a_value_error(encode, value):
    with pytest.raises(ValueError, match="not finite"):
        encode(value)


def test_decode_feedback_of_a_non_feedback_command_is_a_frame_error():
    with pytest.raises(cp.FrameError, match="not a feedback"):
        cp.decode_feedback(cp.HEARTBEAT, bytes(8))


def test_serial_setpoints_with_an_unknown_mode_are_refused():
    with pytest.raises(sp.MessageError, match="mode 7"):
        sp.decode_message(sp.encode_setpoints(1, 7, [0.1]))


def test_serial_board_refuses_more_lengths_than_it_has_spools(twelve_rod):
    rig = make_rig("serial-pty", SimulatedRobot(twelve_rod))
    try:
        n, board = twelve_rod.n_cables, rig.devices[0].board
        malformed = board.malformed_count
        rig.actuators.link.write(sp.encode_setpoints(rig.actuators.link.next_seq(), cp.MODE_TRACK, [0.09] * (n + 2)))
        rig.advance(0.02)
        assert board.malformed_count == malformed + 1 and not np.any(np.isclose(rig.robot.targets, 0.09))
    finally:
        rig.close()


def test_encode_frame_takes_exactly_up_to_max_payload():
    (payload,) = sp.FrameDecoder().feed(sp.encode_frame(bytes(range(1, 256)) * (sp.MAX_PAYLOAD // 255)
                                                        + b"\x01" * (sp.MAX_PAYLOAD % 255)))  # fmt: skip
    assert len(payload) == sp.MAX_PAYLOAD
    with pytest.raises(ValueError, match="exceeds"):
        sp.encode_frame(bytes(sp.MAX_PAYLOAD + 1))


def test_the_decoder_drops_an_endless_frame_once_and_counts_what_it_decodes():
    decoder = sp.FrameDecoder()
    assert decoder.feed(b"\x01" * (2 * sp.MAX_PAYLOAD + 1)) == [] and decoder.oversize == 0
    decoder.feed(b"\x01")  # one byte more than a frame can hold: the buffer is dropped, once
    assert decoder.oversize == 1
    decoder.feed(b"\x00")
    good = sp.encode_clear(1, 2)
    assert decoder.feed(sp.encode_frame(good) * 2) == [good, good] and decoder.frames == 2


def test_a_frame_whose_length_field_lies_is_a_framing_error_not_a_crc_error():
    body = (5).to_bytes(2, "little") + b"\x07\x08"  # says 5 payload bytes, carries 2
    frame = b"\x00" + sp.cobs_encode(body + sp.crc16(body).to_bytes(2, "big")) + b"\x00"
    decoder = sp.FrameDecoder()
    assert decoder.feed(frame + b"\x00" + sp.cobs_encode(b"\x01") + b"\x00") == []
    assert decoder.framing_errors == 2 and decoder.crc_errors == 0 and decoder.frames == 0
