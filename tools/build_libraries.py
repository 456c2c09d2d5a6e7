"""Build the shipped policy libraries: greedy and MGMC policies for every step type of a robot.

    python -m tensegrity_roll.tools.build_libraries [six-rod twelve-rod] [--workers 2] [--out DIR]
        [--dynamic TRIALS [--reuse] [--candidates FILE ...] [--deformation LO HI] [--keep N] [--no-margins]
         [--holds M ...] [--mgmc-landing HOLD ROLL ...] [--releases MOMENT ...]]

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

With `--dynamic TRIALS` (a workstation step; needs the `dynamic` extra, MuJoCo) the policies are
then chosen by their outcome in the dynamic world (`select_dynamic`): the built ones (or, with
`--reuse`, those of the library already in --out; with `--candidates`, those of other library
files too), greedy searches with margins, greedy searches with a landing hold (`--holds`: the held
shape rests on its landing face by that many metres under its weight, `onboard/physics/landing_hold.py`;
what made the six-rod's CO steps land, docs/results/dynamic-world.md), MGMC runs asked for a hold and a
roll margin (`--mgmc-landing`: what made the twelve-rod's DP steps land), and — for a step
type none of whose candidates lands in every screening draw — their deformations scaled down, run
through `tensegrity robustness`'s sweep with the controller's release; per step type the ones that
land in ≥ 95 % of TRIALS draws are kept and record `dynamic_success`, which the lookup ranks first.
With `--releases` every candidate is tried with each of those release moments (when the controller
returns the cables to the neutral); a kept one records the moment it was measured with
(`Policy.release`), which the controller and `tensegrity robustness` then use for that step.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.app.arg_types import at_least
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.onboard.autonomy.controller import ControllerConfig
from tensegrity_roll.onboard.core.atomic import writable_file
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.yaml_text import load_yaml
from tensegrity_roll.onboard.model.robot_files import load_robot
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import landing_hold, stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.physics.robust import ModelError
from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
from tensegrity_roll.policies.library import DYNAMIC_SUCCESS, LIBRARY_DIR, PolicyLibrary, load_library, preference
from tensegrity_roll.policies.policy import RELEASES, Policy
from tensegrity_roll.policies.verify import robust_policy_h, verify_policy
from tensegrity_roll.tools.mgmc import MgmcSettings, mgmc
from tensegrity_roll.tools.tool_main import one_line_errors

PAPER_MGMC = {"six-rod": MgmcSettings(generations=30, samples=500, delta=0.01),
              "twelve-rod": MgmcSettings(generations=25, samples=100, delta=0.01)}  # fmt: skip


def paper_mgmc(robot: str) -> MgmcSettings:
    """The paper's MGMC settings for `robot` (25 generations of 100 samples for another robot)."""
    return PAPER_MGMC.get(robot, MgmcSettings(generations=25, samples=100))


def greedy_policy(structure: Structure, step: str, symmetric: bool, robust: ModelError | None = None,
                  margin: float = 0.0, hold: float | None = None) -> Policy:  # fmt: skip
    """A greedy search's policy (binary levels); `robust`, `margin` and `hold` as `GreedySettings`."""
    choice = stability.step_choice(structure, step)
    settings = GreedySettings(symmetric=symmetric, robust=robust, margin=margin, hold=hold)
    result = greedy_search(structure, choice, settings, mirror=structure.mirror or None)
    return Policy.create(
        structure, step_type=step, base=result.base, axis=result.edge, landing=result.landing,
        lengths=result.lengths, heuristic=result.heuristic, energy=result.energy, method="greedy",
        settings=settings.as_dict(), evaluations=result.evaluations, seconds=result.seconds,
        status="feasible" if result.feasible else result.status,
    )  # fmt: skip


def mgmc_policy(structure: Structure, step: str, settings: MgmcSettings, executor: ProcessPoolExecutor | None,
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
    settings = paper_mgmc(robot)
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
                      f"robust {policy.robust_heuristic:+.4f} m  "
                      f"elastic energy {policy.energy:+8.3f} J over the neutral  "
                      f"{policy.evaluations:6d} evaluations  {policy.seconds:6.2f} s")
    path = out / f"{robot}.yaml"
    library.save(path)
    return path


MARGINS = (0.005, 0.01, 0.02)  # m: extra greedy candidates for the dynamic selection (goal h ≤ −margin)
HOLDS = (0.06, 0.07, 0.08)  # m: extra greedy candidates whose held shape rests on the landing face by this much
SELECT_SEED = 1  # the selection's draws; `tensegrity robustness` reports with seed 0 (other draws)


def extra_candidates(structure: Structure, symmetric: bool, margins: Sequence[float] = MARGINS,
                     holds: Sequence[float] = HOLDS,
                     landings: Sequence[tuple[float, float]] = ()) -> list[Policy]:  # fmt: skip
    """More candidates for the dynamic selection, per step type: greedy searches with a margin
    (`margins`, m) and with a landing hold (`holds`, m), and MGMC runs (the paper's settings,
    uniform start) asked for a landing hold and a roll margin (`landings`: (hold, roll) pairs, m;
    `onboard/physics/landing_hold.py`); those that verify and meet what they were asked. (A robust
    greedy under `robust.SWEEP` takes its full 20 000 evaluations and found no CO step:
    docs/results/robust-steps.md.)"""
    found = []
    searches = [{"margin": m} for m in margins] + [{"hold": h} for h in holds]
    mgmc_settings = paper_mgmc(structure.name)
    for step in structure.step_types:
        policies = [greedy_policy(structure, step.name, symmetric, **options) for options in searches]
        policies += [mgmc_policy(structure, step.name, replace(mgmc_settings, hold=hold, roll=roll), None, 1)
                     for hold, roll in landings]  # fmt: skip
        for policy in policies:
            asked = policy.settings
            if verify_policy(structure, policy).ok and meets_landing(structure, policy, asked.get("hold"),
                                                                     asked.get("roll")):  # fmt: skip
                found.append(replace(policy, robust_heuristic=robust_policy_h(structure, policy, images=True)))
    return found


def meets_landing(structure: Structure, policy: Policy, hold: float | None = None, roll: float | None = None) -> bool:
    """The policy's held shape rests on its landing face by at least `hold` m under its weight
    (`landing_hold.hold_margin`) and has a roll margin (`landing_hold.roll_margin`) of at least
    `roll` m; True for what is not asked. A search that ran out of evaluations first returns a
    policy that does not."""
    if hold is None and roll is None:
        return True
    rows = np.array([stability.step_table(structure).find(policy.base, *policy.axis)])
    shape = relax(structure, np.array(policy.lengths))
    held = hold is None or landing_hold.hold_margin(structure, shape, rows, landing_hold.HOLD_GRAVITY)[0] >= hold
    return bool(held and (roll is None or landing_hold.roll_margin(structure, shape.positions, rows)[0] >= roll))


SCALES = (0.55, 0.65, 0.75, 0.85)  # deformation scales tried on a step type that over-rolls
SCREEN = 4  # trials per candidate in the first round of the dynamic selection


def scaled(structure: Structure, policy: Policy, scale: float) -> Policy | None:
    """The policy with its deformation × `scale` (neutral + scale × (lengths − neutral)), its own h and
    robust h, when it still verifies; else None."""
    neutral = structure.d_neutral
    lengths = np.clip(neutral + scale * (np.array(policy.lengths) - neutral), structure.d_min, structure.d_max)
    candidate = replace(policy, lengths=tuple(float(v) for v in lengths), dynamic_success=None,
                        settings={**policy.settings, "scale": scale})  # fmt: skip
    check = verify_policy(structure, candidate)
    if not check.ok:
        return None
    energy = relax(structure, lengths).energy[0] - relax(structure).energy[0]  # J, as Policy.create records it
    candidate = replace(candidate, heuristic=check.heuristic, energy=float(energy))
    return replace(candidate, robust_heuristic=robust_policy_h(structure, candidate, images=True))


def _rate(structure: Structure, candidates: list[Policy], trials: int, workers: int,
          deformation: tuple[float, float]) -> tuple[list[Policy], list[dict]]:  # fmt: skip
    """The candidates with `dynamic_success` from `trials` draws of the sweep (seed `SELECT_SEED`),
    each with its own release moment (`Policy.release`, else the controller's)."""
    from dataclasses import replace as changed

    from tensegrity_roll.tools import robustness

    sweep = changed(robustness.Sweep(), fraction=deformation)
    config = ControllerConfig()
    rows, _, _ = robustness.robustness(structure, candidates, list(range(len(candidates))), trials, SELECT_SEED,
                                       sweep, None, workers,
                                       release_angle=config.release_angle)  # fmt: skip
    rated = [replace(p, dynamic_success=row["success_rate"]) for p, row in zip(candidates, rows, strict=True)]
    return rated, rows


def select_dynamic(structure: Structure, candidates: Sequence[Policy], trials: int, workers: int,
                   deformation: tuple[float, float], keep: int) -> tuple[list[Policy], list[dict]]:
    """Run the candidates through the dynamic world's sweep (`tools/robustness.py`, seed
    `SELECT_SEED`, the deformation fraction in `deformation`, each candidate's release moment, else
    the controller's): a screen
    of `SCREEN` draws each — where no candidate of a step type lands in all of them, the deformations
    of its three best that roll on × `SCALES` are screened too — then `trials` draws of every candidate that
    landed in all its screen draws. Per step type, up to `keep` of those landing in at least
    `DYNAMIC_SUCCESS` of the trials are kept, best first (success, then robust h) — or the best one
    when none does, up to `keep` of all, by rate (the lookup then ranks them by robust h). Each
    records its `dynamic_success`; of one policy tried with several release moments only the best
    is kept. Returns (kept, summary rows)."""
    rated, rows = _rate(structure, list(candidates), SCREEN, workers, deformation)
    landed = {p.step_type for p in rated if p.dynamic_success == 1.0}
    rolling = sorted(((p, row) for p, row in zip(rated, rows, strict=True)
                      if row["over_roll_rate"] > 0 and p.step_type not in landed),
                     key=lambda pair: -pair[1]["success_rate"] - pair[1]["over_roll_rate"])  # fmt: skip
    parents = [p for step in structure.step_types for p in [p for p, _ in rolling if p.step_type == step.name][:3]]
    extra = [s for p in parents for s in (scaled(structure, p, k) for k in SCALES) if s]
    if extra:
        more, more_rows = _rate(structure, extra, SCREEN, workers, deformation)
        rated, rows = rated + more, rows + more_rows
    finalists = [p for p in rated if p.dynamic_success == 1.0]
    confirmed, final_rows = _rate(structure, finalists, trials, workers, deformation) if finalists else ([], [])
    kept = []
    screened_only = [p for p in rated if p.dynamic_success < 1.0]  # the finalists' rates are the confirmed ones
    for step in structure.step_types:
        good = sorted((p for p in confirmed if p.step_type == step.name), key=preference)
        good = [p for p in good if p.dynamic_success >= DYNAMIC_SUCCESS]
        fallback = sorted((p for p in confirmed + screened_only if p.step_type == step.name),
                          key=lambda p: (-p.dynamic_success, preference(p)))  # fmt: skip
        kept += _distinct(good)[:keep] or _distinct(fallback)[:keep]
    return kept, final_rows


def _distinct(ranked: list[Policy]) -> list[Policy]:
    """The ranked policies without the later ones that differ from an earlier one only in their release moment."""
    seen, kept = set(), []
    for policy in ranked:
        key = (policy.base, policy.axis, policy.lengths)
        if key not in seen:
            seen.add(key)
            kept.append(policy)
    return kept


def with_releases(policies: Sequence[Policy], releases: Sequence[str]) -> list[Policy]:
    """Each policy once per release moment of `releases` (`Policy.release` set to it, its measured
    `dynamic_success` dropped: it was measured with another moment); the policies as they are when
    `releases` is empty."""
    if not releases:
        return list(policies)
    return [replace(p, release=moment, dynamic_success=None) if moment != p.release else p
            for p in policies for moment in releases]  # fmt: skip


def comparison_table(paths: Sequence[Path]) -> str:
    """Markdown: per robot and step type, method, evaluations, seconds, h and the elastic energy in the
    cables over the neutral shape's (from the libraries' recorded metadata)."""
    lines = ["| robot | step | method | start | evaluations | seconds | h (m) | robust h (m) "
             "| elastic energy over the neutral (J) | dynamic success |",
             "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for path in paths:
        data = load_yaml(Path(path).read_text(encoding="utf-8"))
        for p in data["policies"]:
            start = p["settings"].get("init", "")
            target = p["settings"].get("h_target")
            start += f", h ≤ {target:+.4f} then least energy" if target is not None else ""
            notes = {"robust": "robust objective", "margin": "margin {} m", "scale": "deformation × {}",
                     "hold": "hold {} m", "roll": "roll {} m"}
            asked = [text.format(p["settings"][key]) for key, text in notes.items()
                     if p["settings"].get(key) or (key == "roll" and p["settings"].get(key) is not None)]
            release = [f"released at the {p['release']}"] if p.get("release") else []
            start = ", ".join([start] * bool(start) + asked + release)
            landed = p.get("dynamic_success")
            landed = "" if landed is None else f"{landed:.0%}"
            robust = p.get("robust_heuristic")
            robust = f"{robust:+.4f}" if isinstance(robust, float) else str(robust)
            lines.append(f"| {data['robot']} | {p['step_type']} | {p['method']} | {start} | {p['evaluations']} | "
                         f"{p['seconds']:.3f} | {p['heuristic']:+.4f} | {robust} | {p['energy']:.3f} | {landed} |")
    return "\n".join(lines) + "\n"


PROG = "python -m tensegrity_roll.tools.build_libraries"


@one_line_errors(PROG)
def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("robots", nargs="*", default=["six-rod", "twelve-rod"])
    parser.add_argument("--workers", type=at_least(1), default=2)
    parser.add_argument("--out", type=Path, default=LIBRARY_DIR)
    parser.add_argument("--dynamic", type=at_least(0), default=0, metavar="TRIALS",
                        help="then keep only the policies that land in the dynamic world (needs MuJoCo): "
                             "TRIALS draws of the sweep per candidate")
    parser.add_argument("--reuse", action="store_true",
                        help="with --dynamic: take the candidates from the library in --out instead of searching")
    parser.add_argument("--deformation", type=float, nargs=2, default=(0.6, 1.0), metavar=("LO", "HI"),
                        help="with --dynamic: the sweep's deformation fraction range (default 0.6 1.0)")
    parser.add_argument("--keep", type=at_least(1), default=5, help="with --dynamic: at most this many per step type")
    parser.add_argument("--no-margins", action="store_true",
                        help="with --dynamic: no extra greedy candidates with margins")
    parser.add_argument("--holds", type=float, nargs="*", default=list(HOLDS), metavar="M",
                        help="with --dynamic: extra greedy candidates with these landing holds, m "
                             f"(default {' '.join(map(str, HOLDS))}; none when given no value)")
    parser.add_argument("--candidates", type=Path, action="append", default=[], metavar="FILE",
                        help="with --dynamic: the policies of this library file are candidates too (repeatable)")
    parser.add_argument("--mgmc-landing", nargs=2, type=float, action="append", default=[],
                        metavar=("HOLD", "ROLL"),
                        help="with --dynamic: an extra MGMC candidate per step type asked for this landing "
                             "hold and roll margin, m (repeatable)")
    parser.add_argument("--releases", nargs="+", choices=RELEASES, default=[], metavar="MOMENT",
                        help="with --dynamic: try every candidate with each of these release moments "
                             f"({', '.join(RELEASES)}); a kept policy records its moment")
    args = parser.parse_args(argv)
    if args.reuse and not args.dynamic:
        parser.error("--reuse needs --dynamic")
    if not 0 < args.deformation[0] <= args.deformation[1] <= 1:
        parser.error(f"--deformation LO HI: 0 < LO <= HI <= 1, got {args.deformation[0]} {args.deformation[1]}")
    if not all(0 <= m < 1 for m in [*args.holds, *(m for pair in args.mgmc_landing for m in pair)]):
        parser.error("--holds and --mgmc-landing take lengths in metres in [0, 1)")
    for robot in args.robots:  # before hours of searching whose libraries could not then be written
        writable_file(args.out / f"{robot}.yaml", "--out")
    paths = []
    for robot in args.robots:
        path = args.out / f"{robot}.yaml" if args.reuse else build(robot, args.workers, args.out)
        if args.dynamic:
            select_into(path, args.dynamic, args.workers, tuple(args.deformation), args.keep,
                        () if args.no_margins else MARGINS, tuple(args.holds), args.candidates, args.releases,
                        [tuple(pair) for pair in args.mgmc_landing])
        paths.append(path)
    print(comparison_table(paths))
    return 0


def select_into(path: Path, trials: int, workers: int, deformation: tuple[float, float], keep: int,
                margins: Sequence[float] = MARGINS, holds: Sequence[float] = HOLDS,
                more: Sequence[Path] = (), releases: Sequence[str] = (),
                landings: Sequence[tuple[float, float]] = ()) -> None:  # fmt: skip
    """Rewrite the library at `path` (atomically) with the policies `select_dynamic` keeps from it,
    from the library files `more` and from `extra_candidates` with `margins`, `holds` and
    `landings` — each with every release moment of `releases` when given (`with_releases`)."""
    from tensegrity_roll.tools.robustness import table

    library = load_library(path, load_robot(path.stem))
    structure = library.structure
    candidates, seen = [], set()
    extra = extra_candidates(structure, bool(structure.mirror), margins, holds, landings)
    others = [p for file in more for p in load_library(file, structure).policies]
    for policy in with_releases(library.policies + others + extra, releases):
        key = (policy.step_type, policy.base, tuple(round(v, 6) for v in policy.lengths), policy.release)
        if key not in seen:
            seen.add(key)
            candidates.append(policy)
    kept, rows = select_dynamic(structure, candidates, trials, workers, deformation, keep)
    print(f"{structure.name}: {len(candidates)} candidates, {trials} trials each, deformation {deformation}")
    print(table(rows))
    PolicyLibrary(structure, kept).save(path)


if __name__ == "__main__":
    raise SystemExit(main())
