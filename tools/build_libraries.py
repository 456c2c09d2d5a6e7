"""Build the shipped policy libraries: greedy and MGMC policies for every step type of a robot.

    python -m tensegrity_roll.tools.build_libraries [six-rod twelve-rod] [--workers 2] [--out DIR]

Greedy: binary levels; the twelve-rod moves mirror pairs together (the paper's setting). MGMC:
the paper's settings (six-rod 30 generations × 500 samples, twelve-rod 25 × 100, δd = 0.01 m,
uniform first generation), seed 0, and a second MGMC started from the greedy policy that, once
h ≤ 1.25 × greedy's h, keeps the least energy. Robust ones (`onboard/physics/robust.py`, its
default model errors): a greedy search and an MGMC (uniform start) whose objective is the robust
h. (`robust.SWEEP`, the dynamic sweep's errors with partial deformation 0.6–1, found no CO
policy with robust h ≤ 0: docs/results/robust-steps.md.) Each
policy is verified (relaxed, h ≤ 0, landing kind) and its robust h — the worst over its images under
the symmetry group, each meeting other perturbation draws — recorded before it is written;
the lookup prefers policies whose robust h is ≤ 0 (`policies.library.preference`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.robust import ModelError
from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
from tensegrity_roll.policies.library import LIBRARY_DIR, PolicyLibrary
from tensegrity_roll.policies.policy import Policy
from tensegrity_roll.policies.verify import robust_policy_h, verify_policy
from tensegrity_roll.tools.mgmc import MgmcSettings, mgmc

PAPER_MGMC = {"six-rod": MgmcSettings(generations=30, samples=500, delta=0.01),
              "twelve-rod": MgmcSettings(generations=25, samples=100, delta=0.01)}  # fmt: skip


def greedy_policy(structure: Structure, step: str, symmetric: bool, robust: ModelError | None = None) -> Policy:
    choice = stability.step_choice(structure, step)
    settings = GreedySettings(symmetric=symmetric, robust=robust)
    result = greedy_search(structure, choice, settings, mirror=structure.mirror or None)
    return Policy.create(
        structure, step_type=step, base=result.base, axis=result.edge, landing=result.landing,
        lengths=result.lengths, heuristic=result.heuristic, energy=result.energy, method="greedy",
        settings=settings.as_dict(), evaluations=result.evaluations, seconds=result.seconds,
        status="feasible" if result.feasible else result.status,
    )  # fmt: skip


def mgmc_policy(structure: Structure, step: str, settings: MgmcSettings, executor: ProcessPoolExecutor,
                workers: int, initial: Policy | None = None) -> Policy:  # fmt: skip
    """MGMC as the paper runs it, or (with `initial`) started from that policy and asked for
    less energy once h is below 1.25 × the initial's h."""
    choice = stability.step_choice(structure, step)
    if initial is not None:
        settings = replace(settings, h_target=1.25 * initial.heuristic)
    start = np.array(initial.lengths) if initial is not None else None
    result = mgmc(structure, choice, settings, executor=executor, workers=workers, progress=None, initial=start)
    return Policy.create(
        structure, step_type=step, base=result.base, axis=result.edge, landing=result.landing,
        lengths=result.lengths, heuristic=result.heuristic, energy=result.energy, method="mgmc",
        settings={**settings.as_dict(), "workers": workers, "init": "greedy" if initial else "uniform"},
        evaluations=result.evaluations,
        seconds=result.seconds, status="feasible" if result.heuristic <= 0 else "infeasible",
    )  # fmt: skip


def build(robot: str, workers: int, out: Path) -> Path:
    structure = load_robot(robot)
    library = PolicyLibrary(structure)
    symmetric = bool(structure.mirror)
    settings = PAPER_MGMC.get(robot, MgmcSettings(generations=25, samples=100))
    robust = replace(settings, robust=ModelError())
    with ProcessPoolExecutor(workers) as executor:
        for step in structure.step_types:
            greedy = greedy_policy(structure, step.name, symmetric)
            for policy in (greedy, mgmc_policy(structure, step.name, settings, executor, workers),
                           mgmc_policy(structure, step.name, settings, executor, workers, initial=greedy),
                           greedy_policy(structure, step.name, symmetric, ModelError()),
                           mgmc_policy(structure, step.name, robust, executor, workers)):  # fmt: skip
                check = verify_policy(structure, policy)
                if not check.ok:
                    raise TensegrityError(f"{robot} {step.name} {policy.method}: {check.reason}")
                policy = replace(policy, robust_heuristic=robust_policy_h(structure, policy, images=True))
                library.add(policy)
                print(f"{robot} {step.name} {policy.method:6s} h {policy.heuristic:+.4f} m  "
                      f"robust {policy.robust_heuristic:+.4f} m  energy {policy.energy:7.3f} J  "
                      f"{policy.evaluations:6d} evaluations  {policy.seconds:6.2f} s")
    path = out / f"{robot}.yaml"
    library.save(path)
    return path


def comparison_table(paths: Sequence[Path]) -> str:
    """Markdown: per robot and step type, method, evaluations, seconds, h and energy (from the
    libraries' recorded metadata)."""
    import yaml

    lines = ["| robot | step | method | start | evaluations | seconds | h (m) | robust h (m) | energy (J) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for path in paths:
        data = yaml.safe_load(Path(path).read_text())
        for p in data["policies"]:
            start = p["settings"].get("init", "")
            target = p["settings"].get("h_target")
            start += f", h ≤ {target:+.4f} then least energy" if target is not None else ""
            start += (", " if start else "") + "robust objective" if "robust" in p["settings"] else ""
            robust = p.get("robust_heuristic")
            robust = f"{robust:+.4f}" if isinstance(robust, float) else str(robust)
            lines.append(f"| {data['robot']} | {p['step_type']} | {p['method']} | {start} | {p['evaluations']} | "
                         f"{p['seconds']:.3f} | {p['heuristic']:+.4f} | {robust} | {p['energy']:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tensegrity_roll.tools.build_libraries", description=__doc__.split("\n")[0]
    )
    parser.add_argument("robots", nargs="*", default=["six-rod", "twelve-rod"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=LIBRARY_DIR)
    args = parser.parse_args(argv)
    paths = [build(robot, args.workers, args.out) for robot in args.robots]
    print(comparison_table(paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
