"""`tensegrity recompute NAME --broken I-J [...] [--jammed I-J=METRES] [--step TYPE | --base ... --axis I-J]
[--budget SECONDS] [--library FILE] --json`: a policy for the damaged robot, within a time budget."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from tensegrity_roll.onboard.app.commands.greedy import add_robust_arguments, add_step_arguments
    from tensegrity_roll.onboard.search import DEFAULT_BUDGET

    add_step_arguments(parser)
    add_robust_arguments(parser)
    parser.add_argument("--budget", type=float, default=DEFAULT_BUDGET, metavar="SECONDS",
                        help=f"time budget (default {DEFAULT_BUDGET} s)")
    parser.add_argument("--max-evaluations", type=int, default=20_000, help="relaxation budget")
    parser.add_argument("--library", metavar="FILE", help="policy cache: read first, recomputed policies written back")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tensegrity_roll.onboard.app.cli_args import cable_name, cable_names, plural, print_json
    from tensegrity_roll.onboard.app.commands.greedy import (
        gravity_option,
        parse_failures,
        parse_step,
        robust_options,
    )
    from tensegrity_roll.onboard.core.atomic import writable_file
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.search.recompute import CACHED, recompute
    from tensegrity_roll.policies.library import PolicyLibrary, load_library

    structure = load_robot(args.robot)
    if not args.budget > 0:
        raise TensegrityError(f"--budget must be a positive number of seconds, got {args.budget}")
    _, base, edge = parse_step(structure, args)
    broken, jammed = parse_failures(structure, args)
    margin, error = robust_options(args)
    library = None
    if args.library:
        path = Path(args.library)
        if path.is_file():  # read-only answers cached lookups (an onboard library on a read-only root)
            library = load_library(path, structure)
        else:  # made by the search: checked before it
            writable_file(path, "--library")
            library = PolicyLibrary(structure)
        held = len(library.policies)
    outcome = recompute(structure, library, step_type=args.step, base=base, edge=edge, broken=broken,
                        jammed=jammed, budget=args.budget, max_evaluations=args.max_evaluations, margin=margin,
                        robust=error, gravity=gravity_option(args))  # fmt: skip
    policy = outcome.policy
    report = {
        "robot": structure.name,
        "status": outcome.label,
        "code": outcome.status,
        "ok": outcome.ok,
        "message": outcome.message,
        "reason": outcome.reason,
        "broken": cable_names(structure, broken),
        "jammed": {cable_name(structure, c): v for c, v in jammed.items()},
        "neutral_status": outcome.neutral_status,
        "lengths": list(policy.lengths) if policy else None,
        "actuated": cable_names(structure, policy.actuated(structure)) if policy else [],
        "heuristic": policy.heuristic if policy else None,
        "robust_heuristic": policy.robust_heuristic if policy else None,
        "margin": margin,
        "gravity": bool(args.gravity),
        "energy": policy.energy if policy else None,
        "step_type": policy.step_type if policy else args.step,
        "base": list(structure.faces[policy.base].nodes) if policy else None,
        "axis": list(policy.axis) if policy else None,
        "landing": list(structure.faces[policy.landing].nodes) if policy and policy.landing >= 0 else None,
        "evaluations": outcome.evaluations,
        "seconds": outcome.seconds,
        "alternatives": outcome.alternatives,
        "cached": outcome.status == CACHED,
    }
    if args.json:
        print_json(report)
    else:
        print(f"{structure.name}: {report['status']}" + (f": {report['reason']}" if report["reason"] else ""))
        if policy:
            robust = "" if policy.robust_heuristic is None else f" (robust {policy.robust_heuristic:+.4f} m)"
            print(f"  {report['step_type']} base {report['base']} axis {report['axis']}: "
                  f"h {policy.heuristic:+.4f} m{robust}, "
                  f"{len(report['actuated'])} actuated, {plural(outcome.evaluations, 'evaluation')}, "
                  f"{outcome.seconds * 1e3:.0f} ms")
        for other in outcome.alternatives:
            print(f"  alternative: {other['step_type']} over {other['axis']} h {other['heuristic']:+.4f} m")
    if library is not None and len(library.policies) > held:  # after the report: a failed write loses no policy
        library.save(path)
    return 0 if outcome.ok else 1
