"""What `tensegrity hw` talks to: the robot, its bus and its calibration, from a run config and/or flags.

`--config FILE` (a run config: `robot`, `hal`, `calibration`) gives the defaults; `--robot`,
`--hal`, `--interface`, `--channel`, `--bitrate`, `--port` override them. Wire-level verbs (scan,
hold, clear-faults) open the bus itself and speak documented messages; jog and calibrate open
the HAL (`Actuators`: limits, rate limit, calibration applied).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

from tensegrity_roll.hal.backends.registry import ACTUATORS, actuators_from_config, parse
from tensegrity_roll.hal.calibration import load_calibration
from tensegrity_roll.hal.conformance.wire import BoardWire, CanBoardWire, SerialBoardWire
from tensegrity_roll.hal.interfaces import Actuators, open_error
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.onboard.app.cli_args import cable_of, parse_metres, read_data_file
from tensegrity_roll.onboard.app.named import find
from tensegrity_roll.onboard.app.runtime_dir import resolve_ports
from tensegrity_roll.onboard.app.wiring import start_hinted
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure

HAL_FLAGS = ("interface", "channel", "bitrate", "port")


@dataclass
class HwSetup:
    structure: Structure
    hal: dict  # the registry's mapping: kind and options
    calibration: str | None  # path of the calibration file the config names
    config_dir: Path
    source: str = ""  # the run config file, for the hint to start its emulator ("" without --config)

    @property
    def kind(self) -> str:
        return self.hal["kind"]

    def nodes(self) -> list[int]:
        """CAN nodes of the robot's boards."""
        return sorted({cp.board_of(c)[0] for c in range(self.structure.n_cables)})


def setup_from_args(args: argparse.Namespace) -> HwSetup:
    config = {}
    config_dir, source = Path.cwd(), ""
    if args.config:
        path = find("config", args.config)  # a file or a shipped config's name
        config = read_data_file(path)
        if not isinstance(config, dict):
            raise TensegrityError("run config: top level must be a mapping")
        config_dir, source = path.resolve().parent, str(path)
    structure = load_robot(str(args.robot or config.get("robot", "six-rod")))
    hal = dict(config.get("hal") or {})
    if args.hal:
        hal = {"kind": args.hal} if hal.get("kind") != args.hal else hal
    for flag in HAL_FLAGS:
        if getattr(args, flag) is not None:
            hal[flag] = getattr(args, flag)
    if hal.get("kind") not in ("can", "serial"):
        raise TensegrityError("name the bus: --hal can|serial, or a run config with hal.kind")
    calibration = config.get("calibration")
    return HwSetup(structure, resolve_ports(hal), str(config_dir / calibration) if calibration else None, config_dir,
                   source)  # fmt: skip


def bus_options(setup: HwSetup) -> dict:
    """The hal mapping's options, checked and with defaults (the backend registry's)."""
    return parse(setup.hal, ACTUATORS, "hal")[1]


def open_wires(setup: HwSetup) -> list[BoardWire]:
    """One wire per board of the robot (CAN: sharing one bus; serial: the spool board). A port or
    bus that is not there (PortAbsentError) says to start the devices, as `run` does."""
    options = bus_options(setup)
    with start_hinted(setup.source):
        if setup.kind == "can":
            import can

            interface, channel = options["interface"], options["channel"]
            try:
                bus = can.Bus(interface=interface, channel=channel, bitrate=options["bitrate"], **options["options"])
            except (can.CanError, OSError, ValueError, ImportError, RuntimeError) as error:
                raise open_error(f"cannot open CAN bus {interface} {channel}: {error}", error) from None
            return CanBoardWire.for_nodes(bus, setup.nodes(), time.monotonic)
        from tensegrity_roll.hal.backends.serial_backend import open_port

        return [SerialBoardWire(open_port(options["port"], options["baudrate"]), setup.structure.n_cables,
                                time.monotonic)]  # fmt: skip


def close_wires(wires: list[BoardWire]) -> None:
    if wires and isinstance(wires[0], CanBoardWire):
        wires[0].bus.shutdown()
    else:
        for wire in wires:
            wire.close()


ANSWER_AFTER = 0.15  # s: a heartbeat this long after a command reflects it (1.5 heartbeat periods)
ANSWER_DEADLINE = 2.0  # s to wait for that heartbeat


def listen(wires: list[BoardWire], seconds: float) -> None:
    """Poll every wire for `seconds` of wall clock."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for wire in wires:
            wire.poll()
        time.sleep(0.002)


def await_answer(wires: list[BoardWire], sent: float) -> None:
    """Poll until every board that talks has sent a heartbeat `ANSWER_AFTER` s after `sent`
    (monotonic s; earlier ones may have left before the board saw the command), or the deadline."""

    def answered(wire: BoardWire) -> bool:
        times = wire.heard.stream("HEARTBEAT").times
        return not times or times[-1] >= sent + ANSWER_AFTER

    while not all(answered(w) for w in wires) and time.monotonic() < sent + ANSWER_DEADLINE:
        listen(wires, 0.01)


def open_actuators(setup: HwSetup, calibrated: bool = True) -> Actuators:
    """The HAL for the setup (unconfigured, from the backend registry), with the config's
    calibration applied if `calibrated`."""
    structure = setup.structure
    actuators = actuators_from_config(setup.hal, structure, time.monotonic)
    if calibrated and setup.calibration:
        actuators.calibration = load_calibration(setup.calibration, structure.name, structure.n_cables)
    return actuators


def cable_arg(structure: Structure, text: str) -> int:
    """A cable given as its index or as I-J."""
    if text.isdigit():
        if int(text) >= structure.n_cables:
            raise TensegrityError(f"no cable {text}: {structure.name} has cables 0..{structure.n_cables - 1}")
        return int(text)
    return cable_of(structure, text)


def reference_arg(structure: Structure, text: str) -> tuple[int, float]:
    """CABLE=METRES (a measured true length)."""
    if "=" not in text:
        raise TensegrityError(f"{text!r} is not of the form CABLE=METRES")
    name, value = text.split("=", 1)
    return cable_arg(structure, name), parse_metres(value, f"length of cable {name}")

