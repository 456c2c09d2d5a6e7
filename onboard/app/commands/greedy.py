"""`tensegrity greedy NAME --step TYPE [--base I,J,K[,L] --axis I-J] [--broken I-J ...] ...`."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tensegrity_roll.onboard.model.structure import Structure
    from tensegrity_roll.onboard.physics.ground import Gravity
    from tensegrity_roll.onboard.physics.robust import ModelError
    from tensegrity_roll.onboard.physics.stability import StepChoice
    from tensegrity_roll.onboard.search.greedy import GreedyResult


def add_step_arguments(parser: argparse.ArgumentParser) -> None:
    """--step/--base/--axis and the failure options, shared with `recompute`."""
    parser.add_argument("robot", help="shipped robot name or YAML file")
    parser.add_argument("--step", help="step type (six-rod CO/OC/OO, twelve-rod PD/DP/TD)")
    parser.add_argument("--base", help="base polygon as node indices I,J,K[,L]")
    parser.add_argument("--axis", help="rotation edge I-J of the base polygon")
    parser.add_argument("--broken", action="append", default=[], metavar="I-J", help="a broken cable (repeatable)")
    parser.add_argument("--jammed", action="append", default=[], metavar="I-J=METRES",
                        help="a jammed actuator stuck at a length (repeatable)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def add_robust_arguments(parser: argparse.ArgumentParser, margin: float = 0.0) -> None:
    """--margin, --robust and --gravity, shared with `recompute` and `mgmc`."""
    parser.add_argument("--margin", type=float, default=margin, metavar="METRES",
                        help=f"a step must reach h ≤ −margin (default {margin} m)")
    parser.add_argument("--robust", action="store_true",
                        help="judge h as the worst case over perturbed models (onboard/physics/robust.py)")
    add_gravity_argument(parser)


def add_gravity_argument(parser: argparse.ArgumentParser) -> None:
    """--gravity: judge h on the shape resting on its base under its weight (onboard/physics/ground.py)."""
    parser.add_argument("--gravity", action="store_true",
                        help="judge h on the shape resting on its base under its weight (node masses, g = 9.81 m/s²)")


def gravity_option(args: argparse.Namespace) -> Gravity | None:
    """The gravity model of --gravity, or None (the paper's model: no gravity, no ground)."""
    from tensegrity_roll.onboard.physics.ground import Gravity

    return Gravity() if args.gravity else None


def robust_options(args: argparse.Namespace) -> tuple[float, ModelError | None]:
    """(margin m, ModelError or None) from --margin/--robust; TensegrityError on a bad margin."""
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.physics.robust import ModelError

    if not (args.margin >= 0 and args.margin < 1):
        raise TensegrityError(f"--margin must be a length in metres in [0, 1), got {args.margin}")
    return float(args.margin), ModelError() if args.robust else None


EXIT_STATUS = ("exit status: 0 a policy that meets the goal was found (h ≤ −margin, and the robust h too with "
               "--robust), 1 none within the budget (the line says why), 2 bad input (one line names the problem)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.epilog = EXIT_STATUS
    add_step_arguments(parser)
    add_robust_arguments(parser)
    parser.add_argument("--levels", type=int, default=2,
                        help="length levels per actuator, evenly spaced in [d_min, d_max] (default 2: binary; "
                             "at most 101, a 1 mm step on the six-rod)")
    parser.add_argument("--budget", type=float, metavar="SECONDS", help="time budget (anytime: best so far)")
    parser.add_argument("--max-evaluations", type=int, default=20_000, help="relaxation budget")
    parser.add_argument("--symmetric", action="store_true", help="mirror pairs move together")


def parse_step(
    structure: Structure, args: argparse.Namespace
) -> tuple[StepChoice, int | None, tuple[int, int] | None]:
    """(StepChoice, base face or None, edge or None) from --step/--base/--axis."""
    from tensegrity_roll.onboard.app.cli_args import parse_base, parse_pair
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.physics import stability

    base = edge = None
    if args.base:
        base = parse_base(structure, args.base)
        if not args.axis:
            raise TensegrityError("--base needs --axis I-J (the rotation edge)")
        edge = parse_pair(args.axis, "axis")
    elif args.axis:
        raise TensegrityError("--axis needs --base")
    if not args.step and base is None:
        raise TensegrityError("give --step TYPE, or --base and --axis")
    return stability.step_choice(structure, args.step, base, edge), base, edge


def parse_failures(structure: Structure, args: argparse.Namespace) -> tuple[list[int], dict[int, float]]:
    from tensegrity_roll.onboard.app.cli_args import assignments, broken_cables, check_failures

    broken = broken_cables(structure, args.broken)
    jammed = assignments(structure, args.jammed, "--jammed")
    check_failures(structure, broken, jammed)
    return broken, jammed


def search_mirror(structure: Structure, base: int | None, edge: tuple[int, int] | None) -> tuple[int, ...]:
    """The mirror for a symmetric search: the one fixing (base, edge), else the robot file's."""
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.policies.symmetry import stabilising_mirror

    if base is not None:
        element = stabilising_mirror(structure, base, edge)
        if element is None:
            raise TensegrityError(f"no mirror of {structure.name} fixes that base and edge; drop --symmetric")
        return element.nodes
    if not structure.mirror:
        raise TensegrityError(f"robot {structure.name!r} defines no mirror; give --base and --axis")
    return structure.mirror


def step_fields(structure: Structure, base: int, edge: tuple[int, int], landing: int) -> dict:
    """The base, axis and landing polygon of a step as node lists (JSON fields)."""
    return {
        "base": list(structure.faces[base].nodes),
        "axis": list(edge),
        "landing": list(structure.faces[landing].nodes) if landing >= 0 else None,
        "landing_kind": structure.faces[landing].kind if landing >= 0 else None,
    }


def result_report(structure: Structure, result: GreedyResult, step_type: str | None) -> dict:
    from tensegrity_roll.onboard.app.cli_args import cable_names

    return {
        "robot": structure.name,
        "step_type": step_type,
        "status": result.status,
        "feasible": result.feasible,
        "lengths": result.lengths,
        "actuated": cable_names(structure, result.moved),
        "heuristic": result.heuristic,
        "robust_heuristic": result.robust_heuristic,
        "margin": result.margin,
        "meets_margin": result.meets_margin,
        "gravity": result.gravity,
        "reason": result.reason,
        "evaluations": result.evaluations,
        "expansions": result.expansions,
        "energy": result.energy,
        **step_fields(structure, result.base, result.edge, result.landing),
        "seconds": result.seconds,
    }


def print_summary(report: dict) -> None:
    from tensegrity_roll.onboard.app.cli_args import plural
    from tensegrity_roll.onboard.core import results

    status = report["status"]
    if status == "no_prestress":  # nothing searched: no actuation determines the shape
        print(f"{report['robot']} {report['step_type'] or ''}: not found ({report['reason']}), nothing searched "
              f"({report['seconds'] * 1e3:.1f} ms)")  # fmt: skip
        return
    verdict = "found"
    if status != "found":
        verdict = f"{'not found' if report['heuristic'] > 0 else 'tips, goal not met'} ({results.message(status)})"
    robust = "" if report.get("robust_heuristic") is None else f", robust h = {report['robust_heuristic']:+.4f} m"
    print(f"{report['robot']} {report['step_type'] or ''}: {verdict}, h = {report['heuristic']:+.4f} m"
          f"{robust} after {plural(report['evaluations'], 'evaluation')} in {report['seconds'] * 1e3:.1f} ms")
    if report.get("neutral_prestress"):
        print(f"  at neutral lengths {report['neutral_prestress']}")
    print(f"  base {report['base']} over {report['axis']} -> lands on {report['landing']} ({report['landing_kind']})")
    print(f"  actuated {report['actuated']}, elastic energy in the cables {report['energy']:+.4f} J over the "
          "neutral shape")


def run(args: argparse.Namespace) -> int:
    from tensegrity_roll.onboard.app.cli_args import print_json
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.search.greedy import MAX_LEVELS, GreedySettings, greedy_search

    if args.budget is not None and not args.budget > 0:
        raise TensegrityError(f"--budget must be a positive number of seconds, got {args.budget}")
    if not 2 <= args.levels <= MAX_LEVELS:
        raise TensegrityError(f"--levels must be at least 2 (each actuator's two ends) and at most {MAX_LEVELS} "
                              f"(a 1 mm step on the six-rod), got {args.levels}")  # fmt: skip
    if args.max_evaluations < 1:
        raise TensegrityError(f"--max-evaluations must be at least 1, got {args.max_evaluations}")
    structure = load_robot(args.robot)
    choice, base, edge = parse_step(structure, args)
    broken, jammed = parse_failures(structure, args)
    mirror = search_mirror(structure, base, edge) if args.symmetric else None
    margin, error = robust_options(args)
    settings = GreedySettings(levels=args.levels, max_evaluations=args.max_evaluations, time_budget=args.budget,
                              symmetric=args.symmetric, margin=margin, robust=error,
                              gravity=gravity_option(args))  # fmt: skip
    result = greedy_search(structure, choice, settings, broken=broken, jammed=jammed, mirror=mirror)
    report = result_report(structure, result, choice.step_type)
    if result.status == "no_prestress":
        report["neutral_prestress"] = result.reason
    elif not result.feasible and (broken or jammed):  # why nothing tips: say what the relaxation says (0.4 s)
        from tensegrity_roll.onboard.search.prestress import prestress_check

        report["neutral_prestress"] = prestress_check(structure, broken, jammed)[1] or None
    if args.json:
        print_json(report)
    else:
        print_summary(report)
    return 0 if result.ok else 1
