"""The CAN protocol as a DBC file, generated from `can_protocol`'s layouts, for standard bus tools.

The shipped file (`hal/wire/tensegrity-roll.dbc`) covers boards 1..16 (both shipped robots);
boards 17..31 follow the same ids (node << 5 | command). Regenerate it with
`python -m tensegrity_roll.hal.wire.dbc > hal/wire/tensegrity-roll.dbc`; a test checks that the
shipped file is this text and that cantools decodes the package's own frames to the same values.
"""

from __future__ import annotations

from pathlib import Path

from tensegrity_roll.hal.wire import can_protocol as cp

SHIPPED = Path(__file__).with_name("tensegrity-roll.dbc")
NODES = 16
LENGTH = f'({cp.LENGTH_LSB:g},0) [0|0.65535] "m"'
BYTE = '(1,0) [0|255] ""'
BIT = '(1,0) [0|1] ""'
TEMPERATURE = '(1,0) [-128|127] "degC"'

# (name, start bit, bits, signed, scaling text) per message; little-endian (Intel) throughout
LAYOUTS: dict[int, tuple[int, list[tuple[str, int, int, bool, str]]]] = {
    cp.ESTOP: (2, [("counter", 0, 8, False, BYTE), ("magic", 8, 8, False, BYTE)]),
    cp.SETPOINT: (8, [("counter", 0, 8, False, BYTE), ("mode", 8, 8, False, BYTE)]
                  + [(f"length_{s}", 16 + 16 * s, 16, False, LENGTH) for s in range(cp.SLOTS)]),
    cp.FEEDBACK_LENGTH: (8, [("counter", 0, 8, False, BYTE), ("status", 8, 8, False, BYTE)]
                         + [(f"length_{s}", 16 + 16 * s, 16, False, LENGTH) for s in range(cp.SLOTS)]),
    cp.FEEDBACK_CURRENT: (8, [("counter", 0, 8, False, BYTE), ("status", 8, 8, False, BYTE)]
                          + [(f"current_{s}", 16 + 16 * s, 16, True, f'({cp.CURRENT_LSB:g},0) [-32.768|32.767] "A"')
                             for s in range(cp.SLOTS)]),
    cp.HEARTBEAT: (8, [("counter", 0, 8, False, BYTE), ("state", 8, 8, False, BYTE)]
                   + [(f"error_{name.lower()}", 15 + b.bit_length(), 1, False, BIT) for name, b in cp.ERRORS.items()]
                   + [("errors_reserved", 24, 8, False, BYTE), ("temperature", 32, 8, True, TEMPERATURE),
                      ("refused", 40, 8, False, BYTE), ("version", 48, 8, False, BYTE),
                      ("limited", 56, 8, False, BYTE)]),
    cp.CLEAR: (3, [("counter", 0, 8, False, BYTE), ("mask", 8, 16, False, '(1,0) [0|65535] ""')]),
    cp.LIMITS: (8, [("counter", 0, 8, False, BYTE), ("slot", 8, 8, False, BYTE),
                    ("d_min", 16, 16, False, LENGTH), ("d_max", 32, 16, False, LENGTH),
                    ("version", 48, 8, False, BYTE), ("reserved", 56, 8, False, BYTE)]),
}  # fmt: skip
HOST_TO_BOARD = {cp.ESTOP, cp.SETPOINT, cp.CLEAR, cp.LIMITS}
CHOICES = {
    "mode": {cp.MODE_HOLD: "hold", cp.MODE_TRACK: "track"},
    "state": cp.STATE_NAMES,
    "status": cp.STATE_NAMES,
    **{f"length_{s}": {cp.NO_TARGET: "none"} for s in range(cp.SLOTS)},
}


def _message(node: int, command: int) -> tuple[list[str], list[str]]:
    size, signals = LAYOUTS[command]
    ident = cp.arbitration_id(node, command)
    name = cp.COMMAND_NAMES[command] + (f"_{node}" if node else "_ALL")
    board = f"BOARD_{node}" if node else ",".join(f"BOARD_{n}" for n in range(1, NODES + 1))
    sender, receiver = ("HOST", board) if command in HOST_TO_BOARD else (board, "HOST")
    lines = [f"BO_ {ident} {name}: {size} {sender}"]
    values = []
    for signal, start, bits, signed, scaling in signals:
        lines.append(f" SG_ {signal} : {start}|{bits}@1{'-' if signed else '+'} {scaling} {receiver}")
        choices = CHOICES.get(signal)
        if choices and (command == cp.SETPOINT or not signal.startswith("length_")):  # "none" only in a SETPOINT
            values.append(f"VAL_ {ident} {signal} " + " ".join(f'{k} "{v}"' for k, v in choices.items()) + " ;")
    return lines, values


def dbc_text(nodes: int = NODES) -> str:
    """The DBC text for boards 1..`nodes` plus the broadcast ESTOP and CLEAR."""
    messages = [(0, cp.ESTOP), (0, cp.CLEAR)] + [(node, command) for node in range(1, nodes + 1)
                                                  for command in sorted(LAYOUTS) if command != cp.ESTOP]  # fmt: skip
    head = [f'VERSION "tensegrity-roll CAN protocol {cp.PROTOCOL_VERSION}"', "", "NS_ :", "", "BS_:", "",
            "BU_: HOST " + " ".join(f"BOARD_{n}" for n in range(1, nodes + 1)), ""]  # fmt: skip
    body, values = [], []
    for node, command in messages:
        lines, choices = _message(node, command)
        body += [*lines, ""]
        values += choices
    return "\n".join(head + body + values) + "\n"


if __name__ == "__main__":
    print(dbc_text(), end="")
