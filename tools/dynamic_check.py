"""The dynamic world checked against the planner's model, and its step size chosen, with figures:

    python -m tensegrity_roll.tools.dynamic_check [--only relaxation|sag|tip|step-size] [--json]

* relaxation: gravity and ground off, cable damping 30 N·s/m, each robot driven to its first
  shipped policy and left to settle; the largest cable-length difference from `relax` (m);
* sag: gravity on, the robot placed in its relaxed neutral shape on its base and left to settle;
  the centre of mass's drop, the base nodes' and the largest node displacement (m);
* tip: every shipped policy applied slowly (body damping 2 N·s/m, cable damping 30 N·s/m); whether
  the first nodes to touch the ground lie on the face `stability.landing` predicts;
* step size: each robot's first policy for 6 s at 1, 2 and 4 ms; where the centre of mass ends
  (m from the 1 ms run), the face it rests on, and the CPU real-time factor.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from tensegrity_roll.hal.world.dynamic import DynamicConfig, DynamicRobot
from tensegrity_roll.onboard.app.cli_args import print_json
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import load_shipped_library
from tensegrity_roll.tools.tool_main import one_line_errors

ROBOTS = ("six-rod", "twelve-rod")
STEPS = (0.001, 0.002, 0.004)  # s


def _cable_lengths(structure: Structure, positions: np.ndarray) -> np.ndarray:
    return np.linalg.norm(positions[structure.cables[:, 1]] - positions[structure.cables[:, 0]], axis=1)


def relaxation_error(structure: Structure) -> float:
    """m: largest cable-length difference between the settled dynamic shape and `relax`."""
    policy = load_shipped_library(structure).policies[0]
    world = DynamicRobot(structure, config=DynamicConfig(gravity=False, ground=False, cable_damping=30.0,
                                                         presettle=0.0))  # fmt: skip
    world.set_targets(dict(enumerate(policy.lengths)))
    world.settle(15.0)
    relaxed = relax(structure, np.array(policy.lengths)).positions[0]
    return float(np.abs(world.cable_lengths() - _cable_lengths(structure, relaxed)).max())


def sag(structure: Structure) -> dict:
    """The settling of the relaxed neutral shape under gravity on its base (m)."""
    world = DynamicRobot(structure, config=DynamicConfig(presettle=0.0, cable_damping=30.0))
    start = world.world_positions()
    world.settle(15.0)
    end = world.world_positions()
    com = stability.centre_of_mass(structure, np.stack([start, end]))
    base = list(structure.faces[world.base].nodes)
    moved = np.linalg.norm(end - start, axis=1)
    return {"com_drop_m": float(com[0, 2] - com[1, 2]), "base_node_displacement_m": float(moved[base].max()),
            "largest_node_displacement_m": float(moved.max())}  # fmt: skip


def tip_agreement(structure: Structure) -> list[dict]:
    """Each shipped policy's slow tip: the first touching nodes against the predicted face."""
    table = stability.step_table(structure)
    rows = []
    for index, policy in enumerate(load_shipped_library(structure).policies):
        world = DynamicRobot(structure, policy.base, DynamicConfig(body_damping=2.0, cable_damping=30.0))
        world.set_targets(dict(enumerate(policy.lengths)))
        base, touched = set(structure.faces[policy.base].nodes), set()
        while not touched and world.time < 20.0:
            world.advance(0.01)
            touched = set(np.nonzero(world.touching())[0].tolist()) - base
        shape = relax(structure, np.array(policy.lengths)).positions[0]
        row = np.array([table.find(policy.base, *policy.axis)])
        predicted = int(stability.landing(structure, shape[None], row).face[0, 0])
        rows.append({"policy": index, "step_type": policy.step_type, "method": policy.method,
                     "touched": sorted(touched), "predicted": list(structure.faces[predicted].nodes),
                     "agrees": bool(touched) and touched <= set(structure.faces[predicted].nodes)})  # fmt: skip
    return rows


def step_size(structure: Structure) -> list[dict]:
    """The first policy for 6 s at each step size."""
    policy = load_shipped_library(structure).policies[0]
    rows, reference = [], None
    for timestep in STEPS:
        began = time.process_time()
        world = DynamicRobot(structure, policy.base, DynamicConfig(timestep=timestep))
        world.set_targets(dict(enumerate(policy.lengths)))
        world.advance(6.0)
        seconds = time.process_time() - began
        gcom = world.gcom_world()[:2]
        reference = gcom if reference is None else reference
        rows.append({"timestep_s": timestep, "gcom_from_1ms_m": float(np.linalg.norm(gcom - reference)),
                     "face": list(structure.faces[world.resting_face()].nodes), "cpu_realtime_x": 6.0 / seconds,
                     "finite": bool(np.all(np.isfinite(world.world_positions())))})  # fmt: skip
    return rows


PARTS = {"relaxation": ("relaxation_error_m", relaxation_error), "sag": ("sag", sag), "tip": ("tip", tip_agreement),
         "step-size": ("step_size", step_size)}  # fmt: skip


def check(parts: Sequence[str] = tuple(PARTS)) -> dict:
    """{robot: {figure: value}} of the chosen parts (`PARTS`), both robots."""
    report = {}
    for name in ROBOTS:
        structure = load_robot(name)
        report[name] = {PARTS[part][0]: PARTS[part][1](structure) for part in parts}
    return report


PROG = "python -m tensegrity_roll.tools.dynamic_check"


@one_line_errors(PROG)
def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("--only", choices=list(PARTS), action="append",
                        help="only this check (repeatable; e.g. --only sag prints the sag figures in ~20 s)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    report = check(args.only or tuple(PARTS))
    if args.json:
        print_json(report)
        return 0
    for name, figures in report.items():
        print(f"{name}:")
        if "relaxation_error_m" in figures:
            print(f"  relaxation error {figures['relaxation_error_m'] * 1e3:.3f} mm")
        if "sag" in figures:
            s = figures["sag"]
            print(f"  sag: centre of mass {s['com_drop_m'] * 1e3:.2f} mm down, base nodes ≤ "
                  f"{s['base_node_displacement_m'] * 1e3:.2f} mm, "
                  f"largest node {s['largest_node_displacement_m'] * 1e3:.2f} mm")  # fmt: skip
        if "tip" in figures:
            agree = sum(r["agrees"] for r in figures["tip"])
            print(f"  slow tips on the predicted face: {agree}/{len(figures['tip'])}")
            for r in figures["tip"]:
                if not r["agrees"]:
                    print(f"    policy {r['policy']} {r['step_type']} {r['method']}: touched {r['touched']}, "
                          f"predicted {r['predicted']}")  # fmt: skip
        for r in figures.get("step_size", []):
            print(f"  dt {r['timestep_s'] * 1e3:.0f} ms: GCoM {r['gcom_from_1ms_m'] * 1e3:6.1f} mm from the 1 ms run, "
                  f"rests on {r['face']}, {r['cpu_realtime_x']:.1f}x real time (CPU)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
