"""Policy atlas: MGMC policies for every step of every failure case, on local processes or Dask.

    python -m tensegrity_roll.tools.atlas six-rod --out atlas/ [--pairs none|adjacent|all] [--workers 2]
        [--scheduler tcp://HOST:8786] [--generations 10 --samples 100 --seed 0]

Cases are robot × failure set (every single broken cable, plus cable pairs: none, those sharing
a node — the likely double failures — or all) × step type × (base, edge). The robot's symmetry
group reduces them: two cases that a symmetry maps onto each other are computed once (the
canonical case is the smallest image). A failure set without prestress is recorded once, as such.

Each case runs the greedy search, then MGMC restricted to its base and edge (around the greedy
policy when there is one, else uniform), seeded from (seed, case) so a rerun on any executor gives
the same atlas. Results are appended to `journal.jsonl` (one line per case, fsynced)
as they finish: a killed job restarts where it stopped and recomputes nothing it finished. The
atlas itself, `ATLAS/NAME.yaml`, is a policy library (written atomically) that the onboard
library loads and answers for every equivalent failure, base and edge by dictionary lookup.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.app.arg_types import at_least
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
from tensegrity_roll.onboard.search.prestress import prestress_check
from tensegrity_roll.policies.library import PolicyLibrary
from tensegrity_roll.policies.policy import Policy
from tensegrity_roll.policies.symmetry import face_image, symmetry_group
from tensegrity_roll.tools import parallel
from tensegrity_roll.tools.mgmc import MgmcSettings, mgmc
from tensegrity_roll.tools.tool_main import one_line_errors

Case = tuple[tuple[int, ...], str, int, tuple[int, int]]  # (broken cables, step type, base face, edge)


@dataclass(frozen=True)
class AtlasSettings:
    generations: int = 10
    samples: int = 100
    delta: float = 0.01
    seed: int = 0
    pairs: str = "adjacent"  # none | adjacent | all
    steps: tuple[str, ...] = ()  # only these step types (default: all)


def canonical(structure: Structure, case: Case) -> Case:
    """The smallest image of a case under the robot's symmetry group."""
    broken, step, base, edge = case
    images = []
    for g in symmetry_group(structure):
        mapped_edge = tuple(sorted(g.map_nodes(edge)))
        images.append((tuple(sorted(g.map_cable_set(frozenset(broken)))), step, face_image(structure, g, base),
                       mapped_edge))  # fmt: skip
    return min(images)


def failure_sets(structure: Structure, pairs: str) -> list[tuple[int, ...]]:
    singles = [(c,) for c in range(structure.n_cables)]
    if pairs == "none":
        return singles
    doubles = []
    for a, b in itertools.combinations(range(structure.n_cables), 2):
        share = set(map(int, structure.cables[a])) & set(map(int, structure.cables[b]))
        if pairs == "all" or share:
            doubles.append((a, b))
    return singles + doubles


def enumerate_cases(structure: Structure, pairs: str, steps: Sequence[str] = ()) -> tuple[list[Case], dict[Case, Case]]:
    """(distinct canonical cases, every case -> its canonical case)."""
    table = stability.step_table(structure)
    mapping: dict[Case, Case] = {}
    for broken in failure_sets(structure, pairs):
        for step in structure.step_types:
            if steps and step.name not in steps:
                continue
            for row in table.select(step.base, step.landing):
                case = (broken, step.name, int(table.base[row]), tuple(sorted((int(table.a[row]), int(table.b[row])))))
                mapping[case] = canonical(structure, case)
    return sorted(set(mapping.values())), mapping


def case_seed(seed: int, case: Case) -> int:
    digest = hashlib.sha256(json.dumps([seed, *case[:1], *case[1:]], default=list).encode()).digest()
    return int.from_bytes(digest[:4], "little")


def compute_case(structure: Structure, case: Case, settings: AtlasSettings) -> dict:
    """One case's MGMC policy (as a library entry) or the reason there is none. Runs in workers."""
    broken, step, base, edge = case
    began = time.perf_counter()
    _, reason = prestress_check(structure, list(broken), {})
    if reason:
        return {"case": _case_json(case), "status": "no prestress", "reason": reason, "seconds": 0.0}
    choice = stability.step_choice(structure, step, base, edge)
    mgmc_settings = MgmcSettings(generations=settings.generations, samples=settings.samples, delta=settings.delta,
                                 seed=case_seed(settings.seed, case))  # fmt: skip
    seed = greedy_search(structure, choice, GreedySettings(max_evaluations=2000), broken=list(broken))
    initial = seed.lengths if seed.feasible else None  # start MGMC from the greedy policy when there is one
    result = mgmc(structure, choice, mgmc_settings, broken=list(broken), progress=None, initial=initial)
    feasible = bool(np.isfinite(result.heuristic) and result.heuristic <= 0)
    policy = Policy.create(structure, step_type=step, base=base, axis=edge, landing=result.landing,
                           lengths=result.lengths, heuristic=result.heuristic if np.isfinite(result.heuristic) else 1.0,
                           energy=result.energy, method="mgmc", settings={**mgmc_settings.as_dict(), "atlas": True},
                           evaluations=result.evaluations, seconds=time.perf_counter() - began, broken=broken,
                           status="feasible" if feasible else "infeasible")  # fmt: skip
    return {"case": _case_json(case), "status": "feasible" if feasible else "infeasible",
            "policy": policy.to_dict(structure), "seconds": time.perf_counter() - began}  # fmt: skip


def _case_json(case: Case) -> list:
    broken, step, base, edge = case
    return [list(broken), step, base, list(edge)]


def _case_key(entry: list) -> Case:
    return tuple(entry[0]), entry[1], int(entry[2]), tuple(entry[3])


def read_journal(path: Path) -> dict[Case, dict]:
    """Finished cases; a torn last line (a kill mid-write) is ignored."""
    done: dict[Case, dict] = {}
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue
            done[_case_key(entry["case"])] = entry
    return done


def _append(path: Path, entry: dict) -> None:
    with open(path, "a", encoding="utf-8") as stream:
        stream.write(json.dumps(entry) + "\n")
        stream.flush()
        os.fsync(stream.fileno())


@dataclass
class AtlasSummary:
    cases: int  # every (failure, step, base, edge)
    distinct: int  # after symmetry reduction
    computed: int  # this run
    reused: int  # from the journal
    failed: int  # infeasible or no prestress
    seconds: float
    library: Path


def build_atlas(robot: str, out: Path, settings: AtlasSettings, workers: int = 2, scheduler: str | None = None,
                limit: int | None = None, progress: bool = True) -> AtlasSummary:  # fmt: skip
    """Compute (or resume) the atlas of a robot; `limit` stops after that many new cases."""
    began = time.perf_counter()
    structure = load_robot(robot)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / "journal.jsonl"
    distinct, mapping = enumerate_cases(structure, settings.pairs, settings.steps)
    done = read_journal(journal)
    todo = [case for case in distinct if case not in done]
    if limit is not None:
        todo = todo[:limit]
    reused = len([case for case in distinct if case in done])
    def record(entry: dict) -> None:
        _append(journal, entry)
        done[_case_key(entry["case"])] = entry

    parallel.run_all(compute_case, [(structure, case, settings) for case in todo],
                     f"atlas {robot}: new cases ({reused} reused)", scheduler, workers, progress, record)  # fmt: skip
    library = write_library(structure, done.values(), out / f"{structure.name}.yaml")
    failed = sum(1 for case in distinct if case in done and done[case]["status"] != "feasible")
    return AtlasSummary(len(mapping), len(distinct), len(todo), reused, failed, time.perf_counter() - began, library)


def write_library(structure: Structure, entries: Iterable[dict], path: Path) -> Path:
    """The atlas as a policy library of its feasible policies, in case order (deterministic)."""
    from tensegrity_roll.policies.policy import policy_from_dict

    library = PolicyLibrary(structure)
    for entry in sorted(entries, key=lambda e: json.dumps(e["case"])):
        if entry["status"] == "feasible":
            library.add(policy_from_dict(structure, library.robot_hash, entry["policy"], "atlas"))
    library.save(path)
    return path


PROG = "python -m tensegrity_roll.tools.atlas"


@one_line_errors(PROG)
def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("robot")
    parser.add_argument("--out", type=Path, default=Path("atlas"))
    parser.add_argument("--pairs", choices=["none", "adjacent", "all"], default="adjacent")
    parser.add_argument("--workers", type=at_least(1), default=2)
    parser.add_argument("--scheduler", help="Dask scheduler address (default: local processes)")
    parser.add_argument("--generations", type=at_least(1), default=10)
    parser.add_argument("--samples", type=at_least(1), default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--limit", type=at_least(0), help="stop after this many new cases (resume later)")
    parser.add_argument("--step", action="append", default=[], help="only this step type (repeatable)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    settings = AtlasSettings(generations=args.generations, samples=args.samples, seed=args.seed, pairs=args.pairs,
                             steps=tuple(args.step))  # fmt: skip
    summary = build_atlas(args.robot, args.out, settings, args.workers, args.scheduler, args.limit)
    report = {**vars(summary), "library": str(summary.library)}
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(f"{args.robot}: {summary.cases} cases, {summary.distinct} distinct, {summary.computed} computed, "
              f"{summary.reused} reused, {summary.failed} without a policy, {summary.seconds:.1f} s")
        print(f"  atlas: {summary.library}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
