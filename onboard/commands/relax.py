"""`tensegrity relax NAME|FILE [--lengths FILE] [--set I-J=METRES ...] [--broken I-J ...] ...`."""

from __future__ import annotations

import argparse

HELP = "relax a robot to its equilibrium shape for given cable lengths"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help="shipped robot name or YAML file")
    parser.add_argument("--lengths", help="YAML/JSON: a list in cable order or a mapping 'I-J': metres")
    parser.add_argument("--set", action="append", default=[], metavar="I-J=METRES",
                        help="set one cable's actuator length (repeatable)")
    parser.add_argument("--broken", action="append", default=[], metavar="I-J",
                        help="remove a broken cable (repeatable)")
    parser.add_argument("--jammed", action="append", default=[], metavar="I-J=METRES",
                        help="a jammed actuator stuck at a length (repeatable)")
    parser.add_argument("--tol", type=float, default=1e-6, metavar="NEWTONS",
                        help="largest out-of-balance node force (default 1e-6 N)")
    parser.add_argument("--rod-contact", choices=["on", "off"], help="model rod-rod contact (default: robot file)")
    parser.add_argument("--no-polish", action="store_true", help="plain dynamic relaxation, no Newton polish")
    parser.add_argument("--float32", action="store_true", help="relax in single precision")
    parser.add_argument("--max-iterations", type=int, default=20_000)
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from onboard.cli_args import cable_of, lengths_from_data, parse_assignment, print_json, read_data_file
    from onboard.errors import TensegrityError
    from onboard.relax import RelaxSettings, relax
    from onboard.robot_files import load_robot

    structure = load_robot(args.robot)
    lengths = structure.d_neutral.astype(float).copy()
    if args.lengths:
        lengths = lengths_from_data(structure, read_data_file(args.lengths), args.lengths)
    for text in args.set:
        cable, value = parse_assignment(structure, text)
        lengths[cable] = value
    jammed = dict(parse_assignment(structure, text) for text in args.jammed)
    broken = [cable_of(structure, text) for text in args.broken]
    if not args.tol > 0:
        raise TensegrityError(f"--tol must be a positive number of newtons, got {args.tol}")
    settings = RelaxSettings(
        tol=args.tol,
        polish=not args.no_polish,
        dtype="float32" if args.float32 else "float64",
        rod_contact=None if args.rod_contact is None else args.rod_contact == "on",
        max_iterations=args.max_iterations,
    )
    result = relax(structure, lengths, broken=broken, jammed=jammed, settings=settings)
    shape = result.take([0])
    report = {
        "robot": structure.name,
        "converged": bool(shape.converged[0]),
        "status": shape.status[0],
        "positions": shape.positions[0],
        "cable_lengths": shape.cable_lengths[0],
        "actuation": shape.actuation[0],
        "tensions": shape.tensions[0],
        "spring_stretch": shape.spring_stretch[0],
        "rod_compression": shape.rod_compression[0],
        "residual": shape.residual[0],
        "rod_length_error": shape.rod_length_error[0],
        "iterations": shape.iterations[0],
        "ke_resets": shape.ke_resets[0],
        "energy": shape.energy[0],
        "min_stiffness": shape.min_stiffness[0],
        "broken": [[int(a), int(b)] for a, b in structure.cables[broken]],
        "slack": [[int(a), int(b)] for a, b in structure.cables[(shape.tensions[0] <= 0)]],
    }
    if args.json:
        print_json(report)
    else:
        print(f"{structure.name}: {report['status']} after {report['iterations']} iterations "
              f"({report['ke_resets']} kinetic-energy resets)")
        print(f"  residual {report['residual']:.3g} N, rod-length error {report['rod_length_error']:.3g} m")
        low, high = shape.tensions[0].min(), shape.tensions[0].max()
        print(f"  energy {report['energy']:.6g} J, tensions {low:.4g}..{high:.4g} N")
    return 0 if report["converged"] else 1
