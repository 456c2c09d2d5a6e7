"""Failure survey: which steps can the robot still make after cables break? (workstation tool)

    python -m tensegrity_roll.tools.failure_survey [--six-pairs 6] [--twelve-cables 6] [--twelve-pairs 3] [--out DIR]

Breaks each six-rod cable in turn, a sample of twelve-rod cables, and a sample of cable pairs of
each; for every failure set, every step type and every direction (base polygon × rotation edge),
runs the onboard recompute (greedy) and records whether a policy was found, its h,
energy, evaluations and time. Symmetry halves the work twice over: a failure set and a step that a
robot symmetry maps onto another already computed are not recomputed but mapped (their figures
are the computed case's; `computed: false` marks them). Default budget 1 s per step. Writes
`failure-survey.md` and `failure-survey.json`.
"""

from __future__ import annotations

import itertools
import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.app.arg_types import at_least, positive
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.onboard.core.atomic import writable_file, write_text_atomic
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.search.recompute import recompute
from tensegrity_roll.policies.symmetry import face_image, symmetry_group
from tensegrity_roll.tools.tool_main import one_line_errors


def survey_failure(structure: Structure, broken: list[int], budget: float) -> list[dict]:
    """Every step of every type for one failure set, computing one step per symmetry orbit.

    The orbit is taken under the subgroup that maps the failure set onto itself.
    """
    table = stability.step_table(structure)
    keep = frozenset(broken)
    stabiliser = [g for g in symmetry_group(structure) if g.map_cable_set(keep) == keep]
    done: dict[tuple, dict] = {}
    rows = []
    for step in structure.step_types:
        for row in table.select(step.base, step.landing):
            base, axis = int(table.base[row]), (int(table.a[row]), int(table.b[row]))
            key = (step.name, base, frozenset(axis))
            if key not in done:
                began = time.perf_counter()
                outcome = recompute(structure, None, step_type=step.name, base=base, edge=axis, broken=broken,
                                    budget=budget, alternatives=False)  # fmt: skip
                entry = {
                    "found": outcome.status == "found",
                    "status": outcome.status,
                    "heuristic": outcome.policy.heuristic if outcome.policy else None,
                    "energy": outcome.policy.energy if outcome.policy else None,
                    "evaluations": outcome.evaluations,
                    "seconds": time.perf_counter() - began,
                    "computed": True,
                }
                for g in stabiliser:
                    image = (step.name, face_image(structure, g, base), frozenset(g.map_nodes(axis)))
                    done.setdefault(image, {**entry, "computed": False})
                done[key] = entry
            rows.append({"step_type": step.name, "base": list(structure.faces[base].nodes), "axis": list(axis),
                         **done[key]})  # fmt: skip
    return rows


def failure_sets(structure: Structure, singles: int | None, pairs: int, seed: int) -> list[list[int]]:
    """Single failures (all, or a sample) and a sample of distinct pairs, one per symmetry orbit first."""
    rng = np.random.default_rng(seed)
    cables = list(range(structure.n_cables))
    chosen = cables if singles is None else sorted(rng.choice(cables, singles, replace=False).tolist())
    all_pairs = list(itertools.combinations(cables, 2))
    picked = [list(all_pairs[k]) for k in sorted(rng.choice(len(all_pairs), pairs, replace=False))] if pairs else []
    return [[c] for c in chosen] + picked


def summarise(results: list[dict], structure: Structure) -> dict:
    """How many failure sets leave every, some or no direction of each step type (and overall)."""
    summary = {"every": 0, "some": 0, "none": 0, "per_step": {}}
    for step in structure.step_types:
        counts = {"every": 0, "some": 0, "none": 0}
        for result in results:
            found = [r["found"] for r in result["steps"] if r["step_type"] == step.name]
            counts["every" if all(found) else "some" if any(found) else "none"] += 1
        summary["per_step"][step.name] = counts
    for result in results:
        found = [r["found"] for r in result["steps"]]
        summary["every" if all(found) else "some" if any(found) else "none"] += 1
    return summary


def markdown(report: dict) -> str:
    lines = [f"# Failure survey ({report['machine']})", ""]
    for robot in report["robots"]:
        structure = load_robot(robot["robot"])
        lines += [f"## {robot['robot']}", "", f"Summary over {len(robot['failures'])} failure sets: "
                  f"every direction of every step type {robot['summary']['every']}, some "
                  f"{robot['summary']['some']}, none {robot['summary']['none']}.", ""]  # fmt: skip
        steps = [s.name for s in structure.step_types]
        lines += ["| broken | " + " | ".join(f"{s} found" for s in steps) + " | best h (m) | mean evals | s |",
                  "|---|" + "---|" * (len(steps) + 3)]  # fmt: skip
        for result in robot["failures"]:
            cells = []
            for step in steps:
                rows = [r for r in result["steps"] if r["step_type"] == step]
                cells.append(f"{sum(r['found'] for r in rows)}/{len(rows)}")
            hs = [r["heuristic"] for r in result["steps"] if r["found"]]
            evals = np.mean([r["evaluations"] for r in result["steps"]])
            seconds = sum(r["seconds"] for r in result["steps"])
            best = f"{min(hs):+.4f}" if hs else "-"
            name = " ".join(result["broken"]) + ("" if result["computed"] else " (by symmetry)")
            lines.append(f"| {name} | {' | '.join(cells)} | {best} | {evals:.0f} | {seconds:.2f} |")
        lines.append("")
    return "\n".join(lines)


def _orbit_map(
    structure: Structure, broken: list[int], computed: dict[tuple[int, ...], list[dict]]
) -> list[dict] | None:
    """Rows for `broken` mapped from an already surveyed failure set in its symmetry orbit, or None."""
    target = frozenset(broken)
    for source, rows in computed.items():
        for g in symmetry_group(structure):
            if g.map_cable_set(frozenset(source)) == target:
                by_step = {(r["step_type"], frozenset(g.map_nodes(r["base"])), frozenset(g.map_nodes(r["axis"]))): r
                           for r in rows}  # fmt: skip
                mapped = []
                for r in rows:
                    key = (r["step_type"], frozenset(r["base"]), frozenset(r["axis"]))
                    mapped.append({**by_step[key], "base": r["base"], "axis": r["axis"], "computed": False})
                return mapped
    return None


def run_survey(robots: dict[str, tuple[int | None, int]], budget: float, seed: int) -> dict:
    import platform

    report = {"machine": f"{platform.machine()} {platform.processor() or ''} Python {platform.python_version()}",
              "budget": budget, "robots": []}  # fmt: skip
    for name, (singles, pairs) in robots.items():
        structure = load_robot(name)
        results, computed = [], {}
        for broken in failure_sets(structure, singles, pairs, seed):
            steps = _orbit_map(structure, broken, computed)
            if steps is None:
                steps = survey_failure(structure, broken, budget)
                computed[tuple(broken)] = steps
            results.append({"broken": [f"{structure.cables[c][0]}-{structure.cables[c][1]}" for c in broken],
                            "steps": steps, "computed": tuple(broken) in computed})  # fmt: skip
        report["robots"].append({"robot": name, "failures": results, "summary": summarise(results, structure),
                                 "computed_failure_sets": len(computed)})  # fmt: skip
    return report


PROG = "python -m tensegrity_roll.tools.failure_survey"


@one_line_errors(PROG)
def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("--six-pairs", type=at_least(0), default=6, help="sampled cable pairs of the six-rod")
    parser.add_argument("--twelve-cables", type=at_least(0), default=6, help="sampled single cables of the twelve-rod")
    parser.add_argument("--twelve-pairs", type=at_least(0), default=3, help="sampled cable pairs of the twelve-rod")
    parser.add_argument("--budget", type=positive, default=1.0, help="recompute time budget, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("out"))
    args = parser.parse_args(argv)
    outputs = [writable_file(args.out / name, "--out") for name in ("failure-survey.json", "failure-survey.md")]
    report = run_survey({"six-rod": (None, args.six_pairs), "twelve-rod": (args.twelve_cables, args.twelve_pairs)},
                        args.budget, args.seed)  # fmt: skip
    write_text_atomic(outputs[0], json.dumps(report, indent=1))
    write_text_atomic(outputs[1], markdown(report))
    for robot in report["robots"]:
        print(robot["robot"], robot["summary"])
    print(f"wrote {args.out / 'failure-survey.md'} and .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
