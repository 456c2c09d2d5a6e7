"""The shipped DBC file: generated from the codec, and cantools decodes the package's own frames
to the values the codec encoded."""

from __future__ import annotations

import cantools
import pytest
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.wire.dbc import SHIPPED, dbc_text


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(SHIPPED), strict=True)


def decode(db, node, command, data):
    return db.decode_message(cp.arbitration_id(node, command), data, decode_choices=False)


def test_shipped_file_is_the_generated_one(db):
    assert SHIPPED.read_text(encoding="utf-8") == dbc_text()
    assert len(db.messages) == 2 + 16 * 6  # broadcast ESTOP and CLEAR, six messages per board


def test_setpoint_and_feedback_decode_to_the_same_values(db):
    values = decode(db, 5, cp.SETPOINT, cp.encode_setpoint(17, cp.MODE_TRACK, [0.12345, None, 0.08]))
    assert values["counter"] == 17 and values["mode"] == cp.MODE_TRACK
    assert values["length_0"] == pytest.approx(0.12345) and values["length_2"] == pytest.approx(0.08)
    assert round(values["length_1"] / cp.LENGTH_LSB) == cp.NO_TARGET
    named = db.decode_message(cp.arbitration_id(5, cp.SETPOINT), cp.encode_setpoint(1, 0, [None] * 3))
    assert named["length_0"] == "none" and named["mode"] == "hold"
    values = decode(db, 16, cp.FEEDBACK_LENGTH, cp.encode_feedback_length(200, cp.STATE_HOLDING, [0.3, 0.2, 0.0]))
    assert (values["counter"], values["status"]) == (200, cp.STATE_HOLDING)
    assert [values[f"length_{s}"] for s in range(3)] == pytest.approx([0.3, 0.2, 0.0])
    data = cp.encode_feedback_current(3, cp.STATE_TRACKING, [-1.234, 0.5, 32.0])
    values = decode(db, 2, cp.FEEDBACK_CURRENT, data)
    codec = cp.decode_feedback(cp.FEEDBACK_CURRENT, data)
    assert [values[f"current_{s}"] for s in range(3)] == pytest.approx(list(codec.values))  # sign included


def test_heartbeat_limits_clear_estop_decode_to_the_same_values(db):
    errors = cp.ERRORS["WATCHDOG"] | cp.ERRORS["MALFORMED"]
    values = decode(db, 8, cp.HEARTBEAT, cp.encode_heartbeat(9, cp.STATE_HOLDING, errors, -5, 300, limited=3))
    assert (values["state"], values["temperature"], values["refused"], values["version"], values["limited"]) == (
        cp.STATE_HOLDING, -5, 300 & 0xFF, cp.PROTOCOL_VERSION, 3)
    assert {name for name in cp.ERRORS if values[f"error_{name.lower()}"]} == {"WATCHDOG", "MALFORMED"}
    data = cp.encode_limits(4, 2, 0.08, 0.16)
    values, codec = decode(db, 1, cp.LIMITS, data), cp.decode_limits(data)
    assert (values["slot"], values["version"]) == (2, cp.PROTOCOL_VERSION)
    assert (values["d_min"], values["d_max"]) == pytest.approx((codec.d_min, codec.d_max))
    assert decode(db, 3, cp.CLEAR, cp.encode_clear(1, 0x0103))["mask"] == 0x0103
    assert decode(db, 0, cp.ESTOP, cp.encode_estop(7)) == {"counter": 7, "magic": cp.ESTOP_MAGIC}
