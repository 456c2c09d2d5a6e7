"""`hw scan`, `hw hold`, `hw clear-faults`: documented messages straight on the bus, no HAL lifecycle.

Each returns one report per board (JSON-ready dicts); `table` prints them readably.
"""

from __future__ import annotations

import time

from tensegrity_roll.hal.conformance.wire import BoardWire, CanBoardWire
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.onboard.app.hw.setup import HwSetup, await_answer, close_wires, listen, open_wires


def board_report(wire: BoardWire, seconds: float) -> dict:
    """What one board said over the last `seconds`: presence, state, version, latched errors,
    heartbeat rate (Hz), feedback age (s), lengths (m, raw wire values)."""
    heard, now = wire.heard, time.monotonic()
    beats = heard.stream("HEARTBEAT")
    feedback = heard.stream("FEEDBACK_LENGTH" if isinstance(wire, CanBoardWire) else "FEEDBACK")
    beat = heard.heartbeat or {}
    recent = [t for t in beats.times if now - t <= seconds]
    rate = (len(recent) - 1) / (recent[-1] - recent[0]) if len(recent) > 1 and recent[-1] > recent[0] else 0.0
    return {
        "board": wire.node if isinstance(wire, CanBoardWire) else "serial",
        "present": beats.frames > 0 or feedback.frames > 0,
        "state": cp.STATE_NAMES.get(beat.get("state"), beat.get("state")),
        "version": beat.get("version"),
        "errors": [name for name, bit in cp.ERRORS.items() if beat.get("errors", 0) & bit],
        "limited_slots": beat.get("limited"),
        "refused": beat.get("refused"),
        "temperature_c": beat.get("temperature"),
        "heartbeat_hz": round(rate, 1),
        "feedback_age_s": round(now - feedback.times[-1], 3) if feedback.times else None,
        "counter_gaps": beats.gaps + feedback.gaps,
        "lengths_m": [round(v, 5) for v in heard.lengths] if feedback.frames else None,
    }


def scan(setup: HwSetup, seconds: float) -> dict:
    wires = open_wires(setup)
    try:
        listen(wires, seconds)
        boards = [board_report(wire, seconds) for wire in wires]
        strangers = dict(getattr(wires[0], "strangers", {}))
    finally:
        close_wires(wires)
    return {"bus": setup.hal, "seconds": seconds, "protocol_version": cp.PROTOCOL_VERSION, "boards": boards,
            "frames_from_other_nodes": {str(k): v for k, v in strangers.items()}}  # fmt: skip


def hold(setup: HwSetup, seconds: float) -> dict:
    """HOLD to every board, then what they report."""
    wires = open_wires(setup)
    try:
        listen(wires, seconds)
        sent = time.monotonic()
        for wire in wires:
            wire.send_setpoint(cp.MODE_HOLD, [None] * wire.slots)
        await_answer(wires, sent)
        boards = [board_report(wire, seconds) for wire in wires]
    finally:
        close_wires(wires)
    return {"bus": setup.hal, "sent": "HOLD", "boards": boards}


def clear_faults(setup: HwSetup, seconds: float) -> dict:
    """CLEAR of every error bit to every board; each board's errors before and after."""
    wires = open_wires(setup)
    try:
        listen(wires, seconds)
        before = {str(report["board"]): report["errors"] for report in (board_report(w, seconds) for w in wires)}
        sent = time.monotonic()
        for wire in wires:
            wire.send_clear(0xFFFF)
        await_answer(wires, sent)
        boards = [board_report(wire, seconds) for wire in wires]
    finally:
        close_wires(wires)
    for board in boards:
        board["errors_before"] = before[str(board["board"])]
    return {"bus": setup.hal, "sent": "CLEAR 0xffff", "boards": boards}


COLUMNS = (("board", "board"), ("present", "present"), ("state", "state"), ("version", "version"),
           ("errors", "errors"), ("limited_slots", "limited"), ("refused", "refused"),
           ("temperature_c", "°C"), ("heartbeat_hz", "beat Hz"), ("feedback_age_s", "fb age s"))  # fmt: skip
LEGEND = ("limited: slots whose LIMITS arrived; refused: slot targets refused outside the limits since boot (mod 256)\n"
          "beat Hz: heartbeats per second; fb age s: seconds since the last feedback frame")  # fmt: skip


def table(report: dict) -> str:
    """The boards of a report as a fixed-width table."""
    columns = list(COLUMNS)
    if any("errors_before" in board for board in report["boards"]):
        columns.insert(4, ("errors_before", "errors before"))
    rows = [[title for _, title in columns]]
    for board in report["boards"]:
        rows.append([_cell(board.get(key)) for key, _ in columns])
    widths = [max(len(row[i]) for row in rows) for i in range(len(columns))]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip() for row in rows]
    lines.append(LEGEND)
    silent = [str(b["board"]) for b in report["boards"] if not b["present"]]
    if silent:
        lines.append(f"silent: board {', '.join(silent)}")
    return "\n".join(lines)


def _cell(value: object) -> str:
    if isinstance(value, list):
        return ",".join(map(str, value)) or "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    return "-" if value is None else str(value)
