"""`tensegrity robustness NAME [--library FILE | --policy ID ...] [--trials N] [--release MOMENT] [--json]`.

Each policy is executed in the dynamic (MuJoCo) world over a perturbation sweep, one draw per
trial (seeded from --seed, the policy and the trial, so a rerun on any executor is the same):
cable stiffness and node masses each ×U(1 ± 10 %) per member, friction U(0.3, 1.2), cable damping
U(1, 10) N·s/m, actuator error N(0, 2 mm) per cable then the wire's 10 µm quantisation, deformation
fraction U(0.6, 1.0) (the command is neutral + fraction × (policy − neutral)), start yaw U(0, 2π).

A trial runs as the controller does: every cable ramps on a straight line in length space at the
controller's `deform_speed`; the IMU detector (`onboard.autonomy.imu_detect`) watches the IMU, and
the command returns to the neutral at the chosen moment (`--release`; by default the policy's own
moment when its library records one, else the controller's): `tip` (the detector's tip),
`commit` (after the tip, once the neutral shape's centre of mass is `--release-angle` beyond the
rotation edge at the attitude the detector estimates: `onboard/autonomy/release.py`, the
controller's default), `strike` (its strike), `settle` (once the robot has settled on a new face),
each falling back to the later ones' conditions and to the controller's timeouts. The detector is
given the policy's shape for the step, as the controller gives it. The outcome is
judged from the world's ground truth (the face it rests on) once, at least 1 s after the release,
the robot is at rest — by the world's node speeds, or by the IMU detector, as the controller would
judge it before planning its next step (a twelve-rod rocking slowly across its quadrilateral counts
as resting on it):

* success — it rests on the policy's planned landing face;
* over-roll — it touched the planned face with every node (it got there) and rolled on;
* wrong edge — it tipped elsewhere without reaching the planned face;
* no tip — it is still on its base; unsettled — still moving 14 s after the command began.

Per policy: the rate of each, its release moment, and the smallest deformation fraction among the
successes. The JSON report's top-level `release` is the moment of the policies that record none of
their own (`--release`, else the controller's), `releases` every moment the trials ran with. A table,
a PNG (--out), progress on a terminal (stderr); trials run on local processes (--workers) or a
Dask cluster (--scheduler ADDRESS), like the atlas. Needs the `dynamic` extra (MuJoCo).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.autonomy.release import moment as release_moment
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.policies.policy import RELEASES, Policy

OUTCOMES = ("success", "over_roll", "wrong_edge", "no_tip", "unsettled")
CONTROL_PERIOD = 0.02  # s, as the bench
LENGTH_QUANTUM = 1e-5  # m, the CAN and serial protocols' length unit
HORIZON = 14.0  # s after the command starts
AFTER_RELEASE = 1.0  # s at least after the release before judging


@dataclass(frozen=True)
class Sweep:
    """Ranges of the perturbations (SI); a trial draws one value of each."""

    stiffness: float = 0.10  # ± fraction, per cable
    mass: float = 0.10  # ± fraction, per node
    friction: tuple[float, float] = (0.3, 1.2)
    damping: tuple[float, float] = (1.0, 10.0)  # N·s/m, cable damping
    actuator_sigma: float = 0.002  # m, 1 σ per cable
    fraction: tuple[float, float] = (0.6, 1.0)
    yaw: tuple[float, float] = (0.0, 2 * np.pi)


NOMINAL = Sweep(stiffness=0.0, mass=0.0, friction=(0.8, 0.8), damping=(10.0, 10.0), actuator_sigma=0.0,
                fraction=(1.0, 1.0), yaw=(0.0, 0.0))  # fmt: skip


@dataclass(frozen=True)
class Draw:
    """One trial's perturbation."""

    stiffness_scale: tuple[float, ...]
    mass_scale: tuple[float, ...]
    friction: float
    damping: float
    command: tuple[float, ...]  # m, the lengths sent (error, quantisation and limits applied)
    fraction: float
    yaw: float  # rad


def trial_seed(seed: int, policy: int, trial: int) -> int:
    digest = hashlib.sha256(json.dumps([seed, policy, trial]).encode()).digest()
    return int.from_bytes(digest[:4], "little")


def draw(structure: Structure, policy: Policy, sweep: Sweep, rng: np.random.Generator) -> Draw:
    """One perturbation of the world and of the command."""
    fraction = float(rng.uniform(*sweep.fraction))
    neutral = structure.d_neutral
    command = neutral + fraction * (np.array(policy.lengths) - neutral)
    command = command + rng.normal(0.0, sweep.actuator_sigma, structure.n_cables) if sweep.actuator_sigma else command
    command = np.clip(np.round(command / LENGTH_QUANTUM) * LENGTH_QUANTUM, structure.d_min, structure.d_max)
    return Draw(stiffness_scale=tuple(rng.uniform(1 - sweep.stiffness, 1 + sweep.stiffness, structure.n_cables)),
                mass_scale=tuple(rng.uniform(1 - sweep.mass, 1 + sweep.mass, structure.n_nodes)),
                friction=float(rng.uniform(*sweep.friction)), damping=float(rng.uniform(*sweep.damping)),
                command=tuple(float(v) for v in command), fraction=fraction,
                yaw=float(rng.uniform(*sweep.yaw)))  # fmt: skip


def _face_reached(structure: Structure, face: int, touching: np.ndarray) -> bool:
    """Every node of the face on the ground (a non-planar quadrilateral: three of them)."""
    nodes = list(structure.faces[face].nodes)
    return int(touching[nodes].sum()) >= min(len(nodes), 3)


def execute(structure: Structure, policy: Policy, trial: Draw, release: str | None = None,
            release_angle: float | None = None) -> dict:  # fmt: skip
    """Run one trial in the dynamic world; the outcome and what happened (see the module docstring).
    `release` (one of `RELEASES`; when None the policy's own moment, else the controller's) and
    `release_angle` (rad, for `commit`; the controller's when None)."""
    from tensegrity_roll.hal.world.dynamic import DynamicConfig, DynamicRobot
    from tensegrity_roll.onboard.autonomy.controller import ControllerConfig
    from tensegrity_roll.onboard.autonomy.imu_detect import TipStrikeDetector
    from tensegrity_roll.onboard.autonomy.release import EdgeCrossing

    settings = ControllerConfig()
    release = moment(policy, release)
    angle = settings.release_angle if release_angle is None else release_angle
    world = DynamicRobot(structure, policy.base, DynamicConfig(
        stiffness_scale=trial.stiffness_scale, mass_scale=trial.mass_scale, friction=trial.friction,
        cable_damping=trial.damping, start_yaw=trial.yaw))  # fmt: skip
    detector = TipStrikeDetector(structure, policy.base, settings.detector)
    neutral, held = _shapes(structure, policy.lengths)
    detector.set_shape(neutral)
    detector.set_step_shape(held)  # as the controller: the policy's shape
    detector.align_to_base()
    crossing = EdgeCrossing(structure, neutral, policy.axis, policy.landing)
    start, final = world.lengths.copy(), np.array(trial.command)
    ramp = float(np.abs(final - start).max()) / settings.command.deform_speed
    events: dict[str, float] = {}
    released_at = None
    reached = False
    peak = 0.0  # m/s², largest specific force the IMU read after the tip
    while world.time < HORIZON:
        now = world.time
        if released_at is None:
            world.set_targets(dict(enumerate(start + min(1.0, now / ramp if ramp > 0 else 1.0) * (final - start))))
        world.advance(CONTROL_PERIOD)
        samples = [_sample(s) for s in world.take_imu()]
        if "tip" in events and samples:
            peak = max(peak, max(float(np.linalg.norm(s.accel)) for s in samples))
        seen = detector.update(samples, world.time)
        committed = "tip" in events and crossing.committed(detector.down, angle)
        for name, flag in (("tip", seen.tipping), ("commit", committed), ("strike", seen.strike),
                           ("settle", seen.landed_face is not None)):  # fmt: skip
            if flag and name not in events:
                events[name] = world.time
        reached = reached or _face_reached(structure, policy.landing, world.touching())
        if released_at is None and _release_now(release, events, world.time, ramp, settings):
            released_at = world.time
            world.set_targets(dict(enumerate(structure.d_neutral)))
        if released_at is not None and world.time - released_at >= AFTER_RELEASE and (world.at_rest or seen.at_rest):
            break
    face = world.resting_face()
    if not (world.at_rest or seen.at_rest):
        outcome = "unsettled"
    elif face == policy.landing:
        outcome = "success"
    elif face == policy.base:
        outcome = "no_tip"
    else:
        outcome = "over_roll" if reached else "wrong_edge"
    return {"outcome": outcome, "face": face, "reached_planned": reached, "released_at": released_at,
            "events": events, "simulated": world.time, "fraction": trial.fraction,
            "peak_accel": peak}  # fmt: skip


def moment(policy: Policy, release: str | None = None) -> str:
    """The release moment a trial of `policy` runs with: `release` when given, else the policy's own
    (`Policy.release`), else the controller's (`ControllerConfig.release`)."""
    from tensegrity_roll.onboard.autonomy.controller import ControllerConfig

    return release or release_moment(policy, ControllerConfig().release)


@lru_cache(maxsize=64)
def _shapes(structure: Structure, lengths: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(neutral, policy) shapes (N, 3) m, body frame of the neutral: once per worker and policy."""
    from tensegrity_roll.onboard.physics import pose
    from tensegrity_roll.onboard.physics.relax import relax

    neutral = relax(structure).positions[0]
    held = relax(structure, np.array(lengths), start=neutral).positions[0]
    return neutral, pose.align_shape(held, neutral)


def _sample(reading: tuple) -> object:
    from tensegrity_roll.hal.interfaces import ImuSample

    t, accel, gyro = reading
    return ImuSample(time=t, accel=accel, gyro=gyro)


def _release_now(release: str, events: dict[str, float], now: float, ramp: float, settings: object) -> bool:
    """Whether the command goes back to the neutral now: at the chosen moment, or at a later one when
    the chosen one was missed, or on the controller's timeouts (no tip; no landing after a tip)."""
    later = RELEASES[RELEASES.index(release):]
    if any(name in events for name in later):
        return True
    if "tip" not in events and now >= ramp + settings.command.deform_settle:
        return True  # the policy did not tip the robot
    return "tip" in events and now - events["tip"] >= settings.stepper.rotate  # the stepper's ROTATE timeout


def run_policy_trial(structure: Structure, policy: Policy, index: int, trial: int, seed: int, sweep: Sweep,
                     release: str | None, release_angle: float | None = None) -> dict:  # fmt: skip
    """One (policy, trial): its draw and outcome. Runs in workers."""
    began = time.perf_counter()
    rng = np.random.default_rng(trial_seed(seed, index, trial))
    perturbation = draw(structure, policy, sweep, rng)
    result = execute(structure, policy, perturbation, release, release_angle)
    return {"policy": index, "trial": trial, **result, "friction": perturbation.friction,
            "damping": perturbation.damping, "yaw": perturbation.yaw, "seconds": time.perf_counter() - began}


def summarise(structure: Structure, policies: Sequence[Policy], indices: Sequence[int],
              results: list[dict], release: str | None = None) -> list[dict]:  # fmt: skip
    """One row per policy: its release moment (`moment`), rates of each outcome and the smallest
    fraction that still stepped."""
    rows = []
    for index, policy in zip(indices, policies, strict=True):
        mine = [r for r in results if r["policy"] == index]
        counts = Counter(r["outcome"] for r in mine)
        stepped = [r["fraction"] for r in mine if r["outcome"] == "success"]
        rows.append({"policy": index, "step_type": policy.step_type, "method": policy.method,
                     "base": list(structure.faces[policy.base].nodes), "axis": list(policy.axis),
                     "landing": list(structure.faces[policy.landing].nodes), "heuristic": policy.heuristic,
                     "release": moment(policy, release),
                     "trials": len(mine), **{f"{k}_rate": counts[k] / max(len(mine), 1) for k in OUTCOMES},
                     "smallest_fraction": min(stepped) if stepped else None})  # fmt: skip
    return rows


def robustness(structure: Structure, policies: Sequence[Policy], indices: Sequence[int], trials: int, seed: int = 0,
               sweep: Sweep | None = None, release: str | None = None, workers: int = 2, scheduler: str | None = None,
               progress: bool = True,
               release_angle: float | None = None) -> tuple[list[dict], list[dict], float]:  # fmt: skip
    """(summary rows, per-trial results, wall seconds) of every policy × trial; `release` None: each
    policy's own moment (`moment`)."""
    from tensegrity_roll.tools import parallel

    began = time.perf_counter()
    sweep = sweep or Sweep()
    calls = [(structure, policy, index, trial, seed, sweep, release, release_angle)
             for index, policy in zip(indices, policies, strict=True) for trial in range(trials)]
    results = parallel.run_all(run_policy_trial, calls, f"robustness {structure.name}: trials", scheduler, workers,
                               progress)  # fmt: skip
    results.sort(key=lambda r: (r["policy"], r["trial"]))
    return summarise(structure, policies, indices, results, release), results, time.perf_counter() - began


def table(rows: list[dict]) -> str:
    """The summary as a Markdown table."""
    lines = ["| # | step | method | base → landing | h (m) | release | success | over-roll | wrong edge | no tip | "
             "unsettled | smallest fraction |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        smallest = "—" if r["smallest_fraction"] is None else f"{r['smallest_fraction']:.2f}"
        lines.append(f"| {r['policy']} | {r['step_type']} | {r['method']} | {r['base']} → {r['landing']} | "
                     f"{r['heuristic']:+.4f} | {r['release']} | "
                     + " | ".join(f"{r[k + '_rate']:.0%}" for k in OUTCOMES)
                     + f" | {smallest} |")  # fmt: skip
    return "\n".join(lines)


def plot(rows: list[dict], path: Path, title: str) -> Path:
    """Stacked bars of the outcome rates per policy."""
    from tensegrity_roll.tools.plots import _pyplot, _save

    plt = _pyplot()
    figure, axes = plt.subplots(figsize=(max(7, 0.6 * len(rows) + 3), 4))
    labels = [f"{r['policy']} {r['step_type']}\n{r['method']}" for r in rows]
    bottom = np.zeros(len(rows))
    colours = {"success": "tab:green", "over_roll": "tab:orange", "wrong_edge": "tab:red", "no_tip": "tab:grey",
               "unsettled": "tab:purple"}  # fmt: skip
    for outcome in OUTCOMES:
        values = np.array([r[f"{outcome}_rate"] for r in rows])
        axes.bar(labels, values, bottom=bottom, color=colours[outcome], label=outcome.replace("_", " "))
        bottom += values
    axes.set_ylabel("fraction of trials")
    axes.set_ylim(0, 1)
    axes.set_title(title)
    axes.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)  # beside the bars
    axes.tick_params(axis="x", labelsize=7)
    return _save(plt, figure, path)


def select(structure: Structure, library_path: str | None, wanted: Sequence[str]) -> tuple[list[Policy], list[int]]:
    """The library's policies (the shipped one unless a file is given), optionally only those named
    by index or step type in `wanted`; TensegrityError names a bad selection."""
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.policies.library import load_library, load_shipped_library

    library = load_library(library_path, structure) if library_path else load_shipped_library(structure)
    chosen = []
    for token in wanted:
        if token.isdigit() and int(token) < len(library.policies):
            chosen.append(int(token))
        elif any(p.step_type == token.upper() for p in library.policies):
            chosen += [k for k, p in enumerate(library.policies) if p.step_type == token.upper()]
        else:
            raise TensegrityError(f"--policy {token!r}: not a policy index (0..{len(library.policies) - 1}) "
                                  "or a step type of the library")  # fmt: skip
    indices = sorted(set(chosen)) if wanted else list(range(len(library.policies)))
    if not indices:
        raise TensegrityError(f"no policies to check for {structure.name}")
    return [library.policies[k] for k in indices], indices


def run(args: argparse.Namespace) -> int:
    from tensegrity_roll.hal.world.dynamic import require_mujoco
    from tensegrity_roll.onboard.app.cli_args import output_folder, print_json
    from tensegrity_roll.onboard.autonomy.controller import ControllerConfig
    from tensegrity_roll.onboard.core.atomic import write_text_atomic
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.model.robot_files import load_robot

    if args.trials < 1 or args.workers < 1:
        raise TensegrityError("--trials and --workers must be at least 1")
    if args.deformation is not None and not 0 < args.deformation[0] <= args.deformation[1] <= 1:
        raise TensegrityError("--deformation LO HI: 0 < LO <= HI <= 1")
    if args.release_angle is not None and not 0 <= args.release_angle <= 90:
        raise TensegrityError(f"--release-angle must be in [0, 90] degrees, got {args.release_angle}")
    release = args.release or ControllerConfig().release  # for the policies that record no moment of their own
    angle = ControllerConfig().release_angle if args.release_angle is None else math.radians(args.release_angle)
    out = output_folder(args.out, "--out") if args.out else None
    require_mujoco()
    structure = load_robot(args.robot)
    policies, indices = select(structure, args.library, args.policy)
    sweep = NOMINAL if args.nominal else Sweep()
    if args.deformation is not None:
        sweep = replace(sweep, fraction=tuple(args.deformation))
    rows, results, seconds = robustness(structure, policies, indices, args.trials, args.seed, sweep, args.release,
                                        args.workers, args.scheduler, progress=not args.json,
                                        release_angle=angle)  # fmt: skip
    report = {"robot": structure.name, "release": release, "releases": sorted({row["release"] for row in rows}),
              "release_angle": angle, "trials": args.trials,
              "seed": args.seed, "sweep": asdict(sweep), "seconds": seconds, "policies": rows}  # fmt: skip
    said = release if args.release or not any(p.release for p in policies) else f"{release} or the policy's own"
    if out is not None:
        png = plot(rows, out / f"robustness-{structure.name}-{release}.png",
                   f"{structure.name}: {args.trials} trials per policy, release at {said}")
        trials_file = out / f"robustness-{structure.name}-{release}.json"
        write_text_atomic(trials_file, json.dumps({**report, "results": results}, indent=1))
        report.update(png=str(png), results_file=str(trials_file))
    if args.json:
        print_json(report)
    else:
        print(f"{structure.name}: {len(policies)} policies × {args.trials} trials, release at {said}, "
              f"{seconds:.1f} s")
        print(table(rows))
        if args.out:
            print(f"  {report['png']}, {report['results_file']}")
    return 0
