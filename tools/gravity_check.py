"""Gravity and the ground (onboard/physics/ground.py) checked, with figures:

    python -m tensegrity_roll.tools.gravity_check [--json] [--seconds S]

* agreement: each robot placed in its relaxed neutral shape on its base in the dynamic world
  (MuJoCo, gravity on, cable damping 30 N·s/m) and left S s to settle, at friction 0, 0.8 (the
  world's default) and 2; against `ground.settle` (slide and stick): the largest cable-length
  difference, the centre-of-mass height above the base, the largest node distance after a rigid
  fit; and the sag itself (largest cable-length change, centre-of-mass drop);
* policies: every shipped policy's h over its own step without and with gravity, the effective h,
  the landing face, whether the sign or the landing face changes, and the nodes besides the base
  that the held shape puts on the ground (its overhang sagged down onto them).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from tensegrity_roll.onboard.app.arg_types import positive
from tensegrity_roll.onboard.app.cli_args import print_json
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground, stability
from tensegrity_roll.onboard.physics.pose import align_shape
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.policies.library import load_shipped_library
from tensegrity_roll.tools.tool_main import one_line_errors

ROBOTS = ("six-rod", "twelve-rod")
FRICTIONS = (0.0, 0.8, 2.0)


def _cables(structure: Structure, positions: np.ndarray) -> np.ndarray:
    ends = positions[..., structure.cables, :]
    return np.linalg.norm(ends[..., 1, :] - ends[..., 0, :], axis=-1)


def _com_height(structure: Structure, positions: np.ndarray, base: list[int]) -> float:
    return float(stability.centre_of_mass(structure, positions[None])[0, 2] - positions[base, 2].mean())


def agreement(structure: Structure, seconds: float) -> dict:
    """The dynamic world's settled neutral shape against `ground.settle` (m)."""
    from tensegrity_roll.hal.world.dynamic import DynamicConfig, DynamicRobot

    free = relax(structure)
    report: dict = {"worlds": []}
    models = {}
    for friction in FRICTIONS:
        world = DynamicRobot(structure, config=DynamicConfig(presettle=0.0, cable_damping=30.0, friction=friction))
        start = world.world_positions()
        world.advance(seconds)
        settled = world.world_positions()
        base = list(structure.faces[world.base].nodes)
        for mode in ground.FRICTION:
            if mode not in models:
                models[mode] = ground.settle(structure, free, world.base, ground.Gravity(friction=mode)).equilibrium
        sag = float(np.abs(world.cable_lengths() - free.cable_lengths[0]).max())
        entry = {"friction": friction, "sag_cable_m": sag,
                 "com_drop_m": _com_height(structure, start, base) - _com_height(structure, settled, base)}  # fmt: skip
        for mode, model in models.items():
            shape = model.positions[0]
            entry[mode] = {
                "status": model.status[0],
                "cable_m": float(np.abs(_cables(structure, shape) - world.cable_lengths()).max()),
                "com_height_m": abs(_com_height(structure, shape, base) - _com_height(structure, settled, base)),
                "nodes_m": float(np.linalg.norm(align_shape(shape, settled) - settled, axis=1).max()),
            }
        report["worlds"].append(entry)
    report["model_sag_cable_m"] = float(np.abs(models["slide"].cable_lengths[0] - free.cable_lengths[0]).max())
    return report


def policies(structure: Structure) -> list[dict]:
    """Each shipped policy's h without and with gravity over its own step."""
    table = stability.step_table(structure)
    rows = []
    for index, policy in enumerate(load_shipped_library(structure).policies):
        broken = sorted(policy.broken)
        free = relax(structure, np.array(policy.lengths), broken=broken, jammed=dict(policy.jammed))
        settled = ground.settle(structure, free, policy.base, broken=broken)
        grounded = settled.equilibrium
        row = np.array([table.find(policy.base, *policy.axis)])
        beyond = sorted(set(np.flatnonzero(settled.contact[0]).tolist()) - set(settled.facet[0].tolist()))
        entry = {"policy": index, "step_type": policy.step_type, "method": policy.method,
                 "status": grounded.status[0], "other_contacts": beyond}  # fmt: skip
        for name, shape in (("free", free), ("gravity", grounded)):
            entry[name] = {"h_m": float(stability.heuristic(structure, shape.positions, row)[0, 0]),
                           "effective_h_m": float(stability.effective_heuristic(structure, shape.positions, row)[0, 0]),
                           "landing": int(stability.landing(structure, shape.positions, row).face[0, 0])}  # fmt: skip
        entry["sign_changes"] = (entry["free"]["effective_h_m"] <= 0) != (entry["gravity"]["effective_h_m"] <= 0)
        entry["landing_changes"] = entry["free"]["landing"] != entry["gravity"]["landing"]
        rows.append(entry)
    return rows


PROG = "python -m tensegrity_roll.tools.gravity_check"


@one_line_errors(PROG)
def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seconds", type=positive, default=10.0, help="simulated settling time (default 10 s)")
    parser.add_argument("--skip-dynamic", action="store_true", help="policies only (no MuJoCo)")
    args = parser.parse_args(argv)
    report = {}
    for name in ROBOTS:
        structure = load_robot(name)
        report[name] = {"policies": policies(structure)}
        if not args.skip_dynamic:
            report[name]["agreement"] = agreement(structure, args.seconds)
    if args.json:
        print_json(report)
        return 0
    for name, figures in report.items():
        print(f"{name}:")
        found = figures.get("agreement")
        if found:
            print(f"  model sag: cables change by up to {found['model_sag_cable_m'] * 1e3:.3f} mm")
            for w in found["worlds"]:
                gaps = "; ".join(f"{mode}: cables {w[mode]['cable_m'] * 1e6:.1f} µm, CoM height "
                                 f"{w[mode]['com_height_m'] * 1e6:.1f} µm, nodes {w[mode]['nodes_m'] * 1e6:.1f} µm"
                                 for mode in ground.FRICTION)  # fmt: skip
                print(f"  dynamic world, friction {w['friction']}: sag {w['sag_cable_m'] * 1e3:.3f} mm (cables), "
                      f"CoM {w['com_drop_m'] * 1e3:.2f} mm down; {gaps}")  # fmt: skip
        for p in figures["policies"]:
            free, grav = p["free"], p["gravity"]
            flags = (" SIGN" if p["sign_changes"] else "") + (" LANDING" if p["landing_changes"] else "")
            flags += f", held shape also on the ground at {p['other_contacts']}" if p["other_contacts"] else ""
            print(f"  [{p['policy']}] {p['step_type']} {p['method']:7s} h {free['h_m'] * 1e3:+8.2f} -> "
                  f"{grav['h_m'] * 1e3:+8.2f} mm, effective {free['effective_h_m'] * 1e3:+8.2f} -> "
                  f"{grav['effective_h_m'] * 1e3:+8.2f} mm, landing {free['landing']} -> {grav['landing']} "
                  f"({p['status']}){flags}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
