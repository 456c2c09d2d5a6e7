"""`tensegrity relax NAME|FILE [--lengths FILE] [--set I-J=METRES ...] [--broken I-J ...] ...`."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help="shipped robot name or YAML file")
    parser.add_argument("--lengths", help="YAML/JSON: a list in cable order or a mapping 'I-J': metres")
    parser.add_argument("--set", action="append", default=[], metavar="I-J=METRES",
                        help="set one cable's actuator length (repeatable)")
    parser.add_argument("--broken", action="append", default=[], metavar="I-J",
                        help="remove a broken cable (repeatable)")
    parser.add_argument("--jammed", action="append", default=[], metavar="I-J=METRES",
                        help="a jammed actuator stuck at a length (repeatable)")
    parser.add_argument("--allow-out-of-limits", action="store_true",
                        help="accept lengths outside the cables' [d_min, d_max] (a study; never sent to a robot)")
    parser.add_argument("--tol", type=float, default=1e-6, metavar="NEWTONS",
                        help="largest out-of-balance node force (default 1e-6 N)")
    parser.add_argument("--rod-contact", choices=["on", "off"], help="model rod-rod contact (default: robot file)")
    parser.add_argument("--no-polish", action="store_true", help="plain dynamic relaxation, no Newton polish")
    parser.add_argument("--float32", action="store_true", help="relax in single precision")
    parser.add_argument("--max-iterations", type=int, default=20_000, metavar="N",
                        help="dynamic-relaxation iteration cap; reaching it reports status cap (default 20000)")
    parser.add_argument("--gravity", action="store_true",
                        help="rest the shape on its base under its weight (node masses, g = 9.81 m/s²; "
                             "onboard/physics/ground.py): positions in the ground frame, z up")  # fmt: skip
    parser.add_argument("--base", metavar="I,J,K[,L]",
                        help="--gravity: the base polygon it rests on (default: the first base of the first step type)")
    parser.add_argument("--friction", choices=["slide", "stick"], default="slide",
                        help="--gravity: contact nodes slide along the ground (default) or stick where they touch")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from tensegrity_roll.onboard.app.cli_args import (
        assignments,
        broken_cables,
        cable_names,
        check_failures,
        lengths_from_data,
        plural,
        print_json,
        read_data_file,
    )
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax

    structure = load_robot(args.robot)
    lengths = structure.d_neutral.astype(float).copy()
    if args.lengths:
        lengths = lengths_from_data(structure, read_data_file(args.lengths), args.lengths, args.allow_out_of_limits)
    given = assignments(structure, args.set, "--set", args.allow_out_of_limits)
    for cable, value in given.items():
        lengths[cable] = value
    jammed = assignments(structure, args.jammed, "--jammed", args.allow_out_of_limits)
    broken = broken_cables(structure, args.broken)
    check_failures(structure, broken, jammed, given)
    if (args.base or args.friction != "slide") and not args.gravity:
        raise TensegrityError("--base and --friction need --gravity (without it no ground is modelled)")
    if not args.tol > 0:
        raise TensegrityError(f"--tol must be a positive number of newtons, got {args.tol}")
    if args.max_iterations < 1:
        raise TensegrityError(f"--max-iterations must be at least 1, got {args.max_iterations}")
    settings = RelaxSettings(
        tol=args.tol,
        polish=not args.no_polish,
        dtype="float32" if args.float32 else "float64",
        rod_contact=None if args.rod_contact is None else args.rod_contact == "on",
        max_iterations=args.max_iterations,
    )
    result = relax(structure, lengths, broken=broken, jammed=jammed, settings=settings)
    grounded = _on_ground(structure, result, args, broken) if args.gravity else None
    shape = (result if grounded is None else grounded.equilibrium).take([0])
    fields = ("positions", "cable_lengths", "actuation", "tensions", "spring_stretch", "rod_compression",
              "residual", "rod_length_error", "iterations", "ke_resets", "energy", "min_stiffness")
    report = {
        "robot": structure.name,
        "converged": bool(shape.converged[0]),
        "status": shape.status[0],
        "reason": shape.reason[0] if shape.reason else "",  # why a shape is `cap` (onboard/physics/equilibrium.py)
        **{name: getattr(shape, name)[0] for name in fields},
        "broken": cable_names(structure, broken),
        "slack": cable_names(structure, np.nonzero(shape.tensions[0] <= 0)[0]),
        "gravity": grounded is not None,
    }
    if grounded is not None:
        from tensegrity_roll.onboard.physics.stability import centre_of_mass

        report.update(base=[int(n) for n in grounded.facet[0]], reactions=grounded.reactions[0],
                      contact=np.flatnonzero(grounded.contact[0]).tolist(),
                      com_height=float(centre_of_mass(structure, shape.positions)[0, 2]))  # fmt: skip
    if args.json:
        print_json(report)
    else:
        print(f"{structure.name}: {report['status']} after {plural(int(report['iterations']), 'iteration')} "
              f"({plural(int(report['ke_resets']), 'kinetic-energy reset')})")
        if report["status"] == "cap":
            print(f"  why: {cap_reason(report['reason'], args)}")
        print(f"  residual {report['residual']:.3g} N, rod-length error {report['rod_length_error']:.3g} m")
        low, high = shape.tensions[0].min(), shape.tensions[0].max()
        print(f"  elastic energy in the cables {report['energy']:.6g} J, tensions {low:.4g}..{high:.4g} N")
        if grounded is not None:
            print(f"  on the ground (resting facet {report['base']}): centre of mass {report['com_height']:.6f} m "
                  f"high, nodes {report['contact']} in contact")  # fmt: skip
    return 0 if report["converged"] else 1


def cap_reason(reason: str, args: argparse.Namespace) -> str:
    """Why a relaxation stopped at `cap`, in the terms of the flags: the result's `reason` ("stalled:
    …" or "iteration cap")."""
    if reason in ("", "iteration cap"):
        return (f"the iteration cap (--max-iterations {args.max_iterations}) was reached before every node "
                f"force was within --tol {args.tol:g} N")  # fmt: skip
    return reason


def _on_ground(structure, result, args: argparse.Namespace, broken: list[int]):
    """`ground.settle` of the relaxed shape on --base (default: the first base of the first step type)."""
    from tensegrity_roll.onboard.app.cli_args import parse_base
    from tensegrity_roll.onboard.physics import ground

    if args.base:
        face = parse_base(structure, args.base)
    else:
        kinds = [step.base for step in structure.step_types] or [structure.faces[0].kind]
        face = next(f for f, polygon in enumerate(structure.faces) if polygon.kind == kinds[0])
    return ground.settle(structure, result, face, ground.Gravity(friction=args.friction), broken=broken,
                         tol=args.tol)
