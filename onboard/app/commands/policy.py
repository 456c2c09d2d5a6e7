"""`tensegrity policy show|expand|check LIBRARY`: read, expand through symmetry, and verify a library.

LIBRARY is a library file, or a robot name for its shipped library.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from tensegrity_roll.onboard.app.commands import Verb

if TYPE_CHECKING:
    from tensegrity_roll.policies.library import PolicyLibrary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments every verb takes (after the verb)."""
    parser.add_argument("library", help="library YAML file, or a robot name for its shipped library")
    parser.add_argument("--robot", help="robot name or file (default: the one the library names)")
    parser.add_argument("--step", help="only this step type")
    parser.add_argument("--sweep", action="store_true",
                        help="robust h under the dynamic sweep's model errors (robust.SWEEP), not the defaults")
    parser.add_argument("--gravity", action="store_true",
                        help="check: judge h on the shape resting on its base under its weight (node masses, g)")
    parser.add_argument("--json", action="store_true", help="print the policies (or the checked steps) as JSON")
    parser.add_argument("--png", metavar="FILE",
                        help="show: draw one policy's shape in 3D on its base (needs matplotlib)")
    parser.add_argument("--index", type=int, metavar="K",
                        help="show --png: the policy [K] of the listing (default: the first listed; checked "
                             "even without --png)")


def open_library(library: str, robot: str | None) -> PolicyLibrary:
    from tensegrity_roll.onboard.app.cli_args import read_data_file
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.policies.library import load_library, shipped_library_path

    path = Path(library)
    if not path.suffix and not path.exists():
        path = shipped_library_path(library)
        robot = robot or library
    data = read_data_file(path)
    if not isinstance(data, dict) or "robot" not in data:
        raise TensegrityError(f"{str(path)!r} is not a policy library (no 'robot' field)")
    return load_library(path, load_robot(robot or str(data["robot"])))


def chosen_policy(rows: list[dict], index: int | None) -> int | None:
    """The library index of policy [index] (default: the first of `rows`, None when none is
    listed); TensegrityError when `index` is not a listed policy."""
    from tensegrity_roll.onboard.core.errors import TensegrityError

    listed = [row["index"] for row in rows]
    if index is not None and index not in listed:
        shown = ", ".join(map(str, listed)) or "none"
        raise TensegrityError(f"--index {index}: not a listed policy (listed: {shown})")
    return index if index is not None else (listed[0] if listed else None)


def png_file(text: str) -> Path:
    """The PNG file --png names ('.png' added when missing), checked writable before the work;
    TensegrityError when it is a folder or has no name before '.png'."""
    from tensegrity_roll.onboard.core.atomic import writable_file
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.tools.plots import png_path

    if not text.strip() or Path(text).is_dir():
        raise TensegrityError(f"--png {text!r} is {'a folder' if text.strip() else 'empty'}: give a file name")
    if Path(text).name.lower() == ".png":
        raise TensegrityError(f"--png {text!r} has no file name before '.png'")
    return writable_file(png_path(text), "--png")


def draw_policy(library: PolicyLibrary, chosen: int | None, file: Path) -> str:
    """Draw policy [chosen] of the library relaxed, on its base, to `file` (PNG)."""
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.physics.relax import relax
    from tensegrity_roll.tools.plots import plot_step

    if chosen is None:
        raise TensegrityError("--png: no policy to draw (none listed)")
    structure, policy = library.structure, library.policies[chosen]
    broken = sorted(policy.broken)
    neutral = relax(structure, structure.d_neutral, broken=broken)
    shape = relax(structure, list(policy.lengths), start=neutral.positions[0], broken=broken,
                  jammed=dict(policy.jammed))  # fmt: skip
    row = stability.step_table(structure).find(policy.base, *policy.axis)
    title = (f"{structure.name} [{chosen}] {policy.step_type} {policy.method}: base "
             f"{stability.format_nodes(structure.faces[policy.base].nodes)}, axis {policy.axis[0]}-{policy.axis[1]}")
    return str(plot_step(structure, shape.positions[0], shape.tensions[0], policy.actuated(structure), row, file,
                         title))  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from tensegrity_roll.onboard.app.cli_args import cable_names, plural, print_json
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.physics.ground import Gravity
    from tensegrity_roll.onboard.physics.robust import SWEEP, ModelError
    from tensegrity_roll.policies.verify import robust_policy_h, verify_policy

    if args.action != "show" and (args.index is not None or args.png is not None):
        raise TensegrityError(f"--index and --png are for `policy show`, not `policy {args.action}`")
    library = open_library(args.library, args.robot)
    structure = library.structure
    errors = SWEEP if args.sweep else ModelError()
    steps = [structure.step_type(args.step).name] if args.step else [s.name for s in structure.step_types]
    if args.action == "show":
        rows = [{"index": k, **p.to_dict(structure)} for k, p in enumerate(library.policies)
                if p.step_type in steps]  # fmt: skip
        chosen = chosen_policy(rows, args.index)
        png = draw_policy(library, chosen, png_file(args.png)) if args.png is not None else None
        if args.json:
            print_json({"robot": structure.name, "robot_hash": library.robot_hash, "policies": rows,
                        **({"png": png} if png else {})})  # fmt: skip
        else:
            count = plural(len(rows), "policy", "policies")
            print(f"{structure.name} (robot definition hash {library.robot_hash}): {count}")
            for row in rows:
                failures = f" broken {row['broken']}" if row["broken"] else ""
                landed = ("" if row.get("dynamic_success") is None
                          else f", lands in {row['dynamic_success']:.0%} of the dynamic sweep")  # fmt: skip
                print(f"  [{row['index']}] {row['step_type']} {row['method']:9s} base {row['base']} axis {row['axis']} "
                      f"h {row['heuristic']:+.4f} m, elastic energy {row['energy']:+.3f} J over the neutral, "
                      f"{len(row['actuated'])} actuated{failures}{landed}")
            if png:
                print(f"wrote {png}")
        return 0
    table = stability.step_table(structure)
    expanded, failed = [], 0
    for step in steps:
        kind = structure.step_type(step)
        for row in table.select(kind.base, kind.landing):
            base, axis = int(table.base[row]), (int(table.a[row]), int(table.b[row]))
            policy = library.find(step, base, axis)
            entry = {"step_type": step, "base": list(structure.faces[base].nodes), "axis": list(axis),
                     "found": policy is not None}  # fmt: skip
            if policy is not None:
                entry["method"] = policy.method
                if policy.dynamic_success is not None:
                    entry["dynamic_success"] = policy.dynamic_success
                if policy.release is not None:
                    entry["release"] = policy.release
                entry["actuated"] = cable_names(structure, policy.actuated(structure))
                if args.action == "check":
                    check = verify_policy(structure, policy, gravity=Gravity() if args.gravity else None)
                    entry.update(ok=check.ok, heuristic=check.heuristic, reason=check.reason,
                                 robust_heuristic=robust_policy_h(structure, policy, errors))  # fmt: skip
                    failed += not check.ok
            else:
                failed += args.action == "check"
            expanded.append(entry)
    if args.json:
        print_json({"robot": structure.name, "gravity": bool(args.gravity), "steps": expanded, "failed": failed,
                    "robust": sum(e.get("robust_heuristic", 1.0) <= 0 for e in expanded)})  # fmt: skip
    else:
        for entry in expanded:
            state = ("ok" if entry.get("ok") else f"FAIL {entry.get('reason', 'no policy')}") \
                if args.action == "check" else ("" if entry["found"] else "no policy")
            h = f" h {entry['heuristic']:+.4f} m" if "heuristic" in entry else ""
            h += f" (robust {entry['robust_heuristic']:+.4f} m)" if "robust_heuristic" in entry else ""
            h += f" [lands in {entry['dynamic_success']:.0%} of the dynamic sweep" \
                 f"{', released at the ' + entry['release'] if 'release' in entry else ''}]" \
                if "dynamic_success" in entry else ""
            print(f"{entry['step_type']} base {entry['base']} axis {entry['axis']}:{h} "
                  f"{len(entry.get('actuated', []))} actuated {state}")
        if args.action == "check":
            robust = sum(e.get("robust_heuristic", 1.0) <= 0 for e in expanded)
            print(f"{len(expanded) - failed}/{plural(len(expanded), 'step')} verified, {robust} of them robust "
                  "(robust h ≤ 0)")
    return 1 if failed else 0


VERBS = {
    "show": Verb("list the policies (--png: draw one)", None, run),
    "expand": Verb("every base and direction of each step type, through symmetry", None, run),
    "check": Verb("relax and verify the policy of every base and direction (status 1 when one fails)", None, run),
}
