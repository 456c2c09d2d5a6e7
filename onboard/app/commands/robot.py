"""`tensegrity robot NAME|FILE [--json | --yaml]`: show a robot definition."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tensegrity_roll.onboard.model.structure import Structure


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help="shipped robot name (six-rod, twelve-rod, ...) or YAML file")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--json", action="store_true", help="print the parsed robot as JSON")
    group.add_argument("--yaml", action="store_true", help="print the robot file to copy")


def robot_summary(structure: Structure) -> dict:
    from tensegrity_roll.onboard.app.cli_args import pairs

    return {
        "name": structure.name,
        "description": structure.description,
        "hash": structure.definition_hash(),
        "nodes": structure.positions,
        "node_labels": list(structure.node_labels),
        "masses": structure.masses,
        "rods": pairs(structure.rods),
        "rod_lengths": structure.rod_lengths,
        "cables": pairs(structure.cables),
        "faces": [{"nodes": list(f.nodes), "kind": f.kind} for f in structure.faces],
        "step_types": {s.name: {"base": s.base, "landing": s.landing} for s in structure.step_types},
        "parameters": {
            "springs_per_cable": structure.springs_per_cable.astype(int),
            "stiffness": structure.stiffness,
            "rest_length": structure.rest_length,
            "d_min": structure.d_min,
            "d_max": structure.d_max,
            "d_neutral": structure.d_neutral,
            "rod_diameter": structure.rod_diameter,
            "rod_contact": structure.rod_contact,
        },
        "mirror": list(structure.mirror),
    }


def run(args: argparse.Namespace) -> int:
    from tensegrity_roll.onboard.app.cli_args import print_json
    from tensegrity_roll.onboard.model.robot_files import load_robot, robot_text

    if args.yaml:
        load_robot(args.robot)  # validate before printing
        sys.stdout.write(robot_text(args.robot))
        return 0
    structure = load_robot(args.robot)
    summary = robot_summary(structure)
    if args.json:
        print_json(summary)
        return 0
    kinds: dict[str, int] = {}
    for face in structure.faces:
        kinds[face.kind] = kinds.get(face.kind, 0) + 1
    print(f"{structure.name}: {structure.n_nodes} nodes, {structure.n_rods} rods, {structure.n_cables} cables")
    print(f"  faces: {', '.join(f'{n} {k}' for k, n in sorted(kinds.items()))}")
    print(f"  step types: {', '.join(s.name for s in structure.step_types) or 'none'}")
    print(f"  d in [{structure.d_min.min()}, {structure.d_max.max()}] m, neutral {structure.d_neutral.mean()} m")
    print(f"  definition hash {summary['hash']}")
    return 0
