"""`tensegrity evaluate NAME --lengths FILE (--step TYPE | --base I,J,K[,L] --axis I-J) [--json] [--png FILE]`.

For given actuator lengths: the relaxed shape's h for every edge of the base, the edge it crosses
first, the face it lands on, its energy and the facet it rests on. With --step, the base is the one
whose step of that type comes closest to tipping; with --base/--axis, that base (the axis is the
step asked about and is drawn). --png draws the shape in 3D (needs matplotlib, the `tools` extra).
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from tensegrity_roll.onboard.app.commands.greedy import add_step_arguments

    add_step_arguments(parser)
    parser.add_argument("--lengths", required=True, metavar="FILE",
                        help="YAML/JSON: a list in cable order or a mapping 'I-J': metres (others neutral)")
    parser.add_argument("--allow-out-of-limits", action="store_true",
                        help="accept lengths outside the cables' [d_min, d_max] (a study)")
    parser.add_argument("--png", metavar="FILE", help="draw the shape in 3D on its base (needs matplotlib)")


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from tensegrity_roll.onboard.app.cli_args import cable_names, lengths_from_data, print_json, read_data_file
    from tensegrity_roll.onboard.app.commands.greedy import parse_failures, parse_step
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.physics.relax import relax
    from tensegrity_roll.onboard.physics.step_report import step_report

    structure = load_robot(args.robot)
    choice, _, _ = parse_step(structure, args)
    broken, jammed = parse_failures(structure, args)
    lengths = lengths_from_data(structure, read_data_file(args.lengths), args.lengths, args.allow_out_of_limits)
    for cable, value in jammed.items():
        lengths[cable] = value
    neutral = relax(structure, structure.d_neutral, broken=broken)
    shape = relax(structure, lengths, start=neutral.positions[0], broken=broken, jammed=jammed)
    effective, rows = stability.best_step(structure, shape.positions, choice)
    row = int(rows[0])
    report = step_report(structure, shape, int(stability.step_table(structure).base[row]))
    actuated = [c for c in np.nonzero(np.abs(lengths - structure.d_neutral) > 1e-9)[0] if c not in broken]
    table = stability.step_table(structure)
    result = {
        "robot": structure.name,
        "status": shape.status[0],
        "converged": bool(shape.converged[0]),
        "step_type": choice.step_type,
        "axis": [int(table.a[row]), int(table.b[row])],
        "step_effective_h": float(effective[0]),
        **report.as_dict(),
        "energy_change": float(shape.energy[0] - neutral.energy[0]),
        "actuated": cable_names(structure, actuated),
        "broken": cable_names(structure, broken),
    }
    if args.png:
        from tensegrity_roll.tools.plots import plot_step

        result["png"] = str(plot_step(structure, shape.positions[0], shape.tensions[0], actuated, row, args.png,
                                      f"{structure.name}: base {stability.format_nodes(report.base)}, "
                                      f"axis {result['axis'][0]}-{result['axis'][1]}"))  # fmt: skip
    if args.json:
        print_json(result)
        return 0 if result["converged"] else 1
    print(f"{structure.name}: {result['status']}, elastic energy in the cables {report.energy:.4f} J "
          f"({result['energy_change']:+.4f} J from the neutral)")
    print(f"  base {stability.format_nodes(report.base)} ({report.base_kind}), resting on "
          f"{stability.format_nodes(report.resting_facet)}")
    for k, e in enumerate(report.edges):
        mark = " <- crossed first" if k == report.first else ""
        lands = f"-> {stability.format_nodes(e.landing)} ({e.landing_kind})" if e.landing else "-> no face"
        print(f"  edge {e.axis[0]}-{e.axis[1]}: h {e.h:+.4f} m, effective {e.effective_h:+.4f} m {lands}{mark}")
    verdict = "tips" if report.tips else "stays"
    print(f"  {verdict}: first edge {result['first_edge'][0]}-{result['first_edge'][1]}"
          + (f", landing on {stability.format_nodes(report.edges[report.first].landing)}" if report.tips
             and report.edges[report.first].landing else ""))  # fmt: skip
    if result.get("png"):
        print(f"  wrote {result['png']}")
    return 0 if result["converged"] else 1
