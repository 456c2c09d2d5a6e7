"""`tensegrity hw VERB`: the first hour with a real robot (docs/hal-protocol.md, "Bring-up").

    tensegrity hw scan --hal can --interface socketcan --channel can0 --robot six-rod
    tensegrity hw jog 0-4 -0.005 --config robot.yaml     # one cable 5 mm shorter
    tensegrity hw hold --config robot.yaml
    tensegrity hw clear-faults --config robot.yaml
    tensegrity hw calibrate --config robot.yaml --length 0-4=0.2513 --zero-tension
    tensegrity hw conformance --hal can --emulated        # the package's own boards

The bus comes from `--config` (a run config) and/or the bus flags. Every verb prints a table, or
JSON with `--json`. Exit status: 0 done, 1 a jog that did not arrive or a conformance check that
failed, 2 bad input (a port or bus that cannot be opened included), 3 a device fault: a board that
does not answer (scan, hold, clear-faults: after the table) or refuses activation (jog, calibrate).
"""

from __future__ import annotations

import argparse

MAX_SECONDS = 600.0  # s: the longest --seconds (listening, averaging) or --timeout (a jog) any verb takes


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="run config: a YAML file or a shipped name (robot, hal, calibration)")
    parser.add_argument("--robot", help="robot name or file (default: the config's, else six-rod)")
    parser.add_argument("--hal", choices=["can", "serial"], help="bus kind (default: the config's)")
    parser.add_argument("--interface", help="python-can interface (socketcan, udp_multicast, virtual, ...)")
    parser.add_argument("--channel", help="python-can channel (can0, a multicast group, ...)")
    parser.add_argument("--bitrate", type=int, help="CAN bit/s")
    parser.add_argument("--port", help="serial port or pyserial URL of the spool board")
    parser.add_argument("--json", action="store_true", help="print JSON")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    scan = verbs.add_parser("scan", help="boards present, state, version, latched faults, heartbeat rate, feedback age")
    scan.add_argument("--seconds", type=float, default=1.0, help="how long to listen")
    jog = verbs.add_parser("jog", help="move one cable (rate-limited, within its limits), then hold")
    jog.add_argument("cable", help="cable index or I-J")
    jog.add_argument("metres", type=float, help="signed change of length, m (negative: shorter)")
    jog.add_argument("--absolute", action="store_true", help="METRES is the target length, not a change")
    jog.add_argument("--timeout", type=float, default=10.0, help="s to arrive")
    hold = verbs.add_parser("hold", help="HOLD every board, then report")
    clear = verbs.add_parser("clear-faults", help="CLEAR every error bit on every board, then report")
    for verb in (hold, clear):
        verb.add_argument("--seconds", type=float, default=0.3, help="how long to listen before sending")
    calibrate = verbs.add_parser("calibrate", help="length offsets and tension-sensor zeros into a calibration file")
    calibrate.add_argument("--length", action="append", default=[], metavar="CABLE=METRES",
                           help="a cable's measured true length (repeatable)")  # fmt: skip
    calibrate.add_argument("--zero-tension", action="store_true", help="cables unloaded: zero every tension sensor")
    calibrate.add_argument("--out", help="calibration file (default: the config's, else calibration.yaml)")
    calibrate.add_argument("--seconds", type=float, default=1.0, help="s of feedback to average")
    conformance = verbs.add_parser("conformance", help="the protocol conformance checks against one board")
    conformance.add_argument("--emulated", action="store_true", help="against the package's emulated board")
    conformance.add_argument("--node", type=int, default=1, help="CAN node of the board to check")
    conformance.add_argument("--step", type=float, default=-0.002, help="m each slot moves when tracking")
    for verb in (scan, jog, hold, clear, calibrate, conformance):
        add_bus_arguments(verb)


def run(args: argparse.Namespace) -> int:
    import math

    from tensegrity_roll.onboard.app.cli_args import print_json
    from tensegrity_roll.onboard.app.hw import bus_verbs, conformance, hal_verbs
    from tensegrity_roll.onboard.app.hw.setup import cable_arg, reference_arg, setup_from_args
    from tensegrity_roll.onboard.core.errors import DeviceFaultError, TensegrityError

    for name in ("seconds", "timeout"):
        value = getattr(args, name, 1.0)
        if not (0 < value <= MAX_SECONDS and math.isfinite(value)):
            raise TensegrityError(f"--{name} must be positive and at most {MAX_SECONDS:g} s, got {value:g}")
    if args.verb == "conformance" and not (math.isfinite(args.step) and 0 < abs(args.step) <= 0.05):
        raise TensegrityError(f"--step must be a length in metres, nonzero and within ±0.05, got {args.step}")
    if args.verb == "conformance":
        report = conformance.conformance(args)
        print_json(report) if args.json else print(conformance.table(report))
        return 0 if report["passed"] else 1
    setup = setup_from_args(args)
    if args.verb in ("scan", "hold", "clear-faults"):
        action = {"scan": bus_verbs.scan, "hold": bus_verbs.hold, "clear-faults": bus_verbs.clear_faults}[args.verb]
        report = action(setup, args.seconds)
        print_json(report) if args.json else print(bus_verbs.table(report))
        silent = [str(board["board"]) for board in report["boards"] if not board["present"]]
        if silent:
            raise DeviceFaultError(f"board {', '.join(silent)} did not answer within {args.seconds} s")
        return 0
    if args.verb == "jog":
        report = hal_verbs.jog(setup, cable_arg(setup.structure, args.cable), args.metres, args.absolute,
                               args.timeout)  # fmt: skip
        print_json(report) if args.json else print(hal_verbs.jog_text(report, setup.structure))
        return 0 if report["reached"] else 1
    references = dict(reference_arg(setup.structure, text) for text in args.length)
    report = hal_verbs.calibrate(setup, args.out, references, args.zero_tension, args.seconds)
    print_json(report) if args.json else print(hal_verbs.calibrate_text(report, setup.structure))
    return 0
