"""The bench run: the simulated robot rolls toward a goal through a chosen HAL, on a simulated clock.

The world (simulated robot and emulated devices) and the onboard controller alternate at the
control rate; scene faults are injected into the world when the controller begins the named step.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tensegrity_roll.hal.rig import make_rig
from tensegrity_roll.hal.world.factory import make_world
from tensegrity_roll.hal.world.plant import Plant
from tensegrity_roll.hal.world.quasi_static import SimConfig
from tensegrity_roll.onboard.app.cli_args import cable_name
from tensegrity_roll.onboard.app.scene import Fault, Scene
from tensegrity_roll.onboard.autonomy.controller import Controller, ControllerConfig
from tensegrity_roll.onboard.autonomy.runlog import RunLog
from tensegrity_roll.onboard.autonomy.stepper import State
from tensegrity_roll.policies.library import PolicyLibrary, load_libraries

CONTROL_PERIOD = 0.02  # s (50 Hz)
TIME_PER_STEP = 40.0  # s of simulated time allowed per step


@dataclass
class BenchResult:
    summary: dict
    log: Path
    landed_faces: list[list[int]]
    polygons: list[list[list[float]]]  # landed polygons on the ground, (k, 2) m each
    path: list[list[float]]
    seconds: float  # wall
    simulated: float  # s
    refused: int  # commands the devices refused (must be 0)
    events: list[dict] = field(default_factory=list)  # faults seen: kind, label, where (x, y m) on the path


def claim_log_path(out: Path, stem: str) -> Path:
    """A new file `out`/`stem`.jsonl (or `stem`-2.jsonl, ...), created exclusively so that two runs
    started in the same second never share a log."""
    for k in range(1, 10_000):
        path = out / (f"{stem}.jsonl" if k == 1 else f"{stem}-{k}.jsonl")
        try:
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free log name for {stem} in {out}")


def describe_failure(entry: dict) -> str:
    """One failure the controller recorded, in words: 'cable_break 0-4', 'step_failed (no tip)'."""
    if entry["kind"] == "step_failed":
        return f"step {entry['step']} failed ({entry['why']}) over {'-'.join(map(str, entry['axis']))}"
    return f"{entry['kind']} {entry.get('cable', '')}".rstrip()


def landing_latency(landings: list[dict], history: list[dict]) -> dict:
    """How long after the robot came to rest the controller recognised each landing: per landing
    the controller logged (`time` s, `face` nodes), the world's landing on the same face (`history`:
    `rested` s, `base` face index, nodes resolved by the caller as `nodes`; or with all the face's
    nodes among its `contact` nodes, when it has them: a sagging robot lies on two faces at once,
    which the world and the controller may name differently) nearest in time, each used once.
    {"values": [s ...], "max": s, "mean": s, "unmatched": landings with no world landing on their
    face}; None for max and mean without a match."""
    values, unmatched, used = [], 0, set()
    for landing in landings:
        candidates = [k for k, entry in enumerate(history) if k not in used and (
            entry["nodes"] == landing["face"] or set(landing["face"]) <= set(entry.get("contact", ())))]
        if not candidates:
            unmatched += 1
            continue
        k = min(candidates, key=lambda c: abs(landing["time"] - history[c]["rested"]))
        used.add(k)
        values.append(round(landing["time"] - history[k]["rested"], 6))
    return {"values": values, "max": max(values) if values else None,
            "mean": float(np.mean(values)) if values else None, "unmatched": unmatched}  # fmt: skip


def run_bench(scene: Scene, hal: str, steps: int | None, out: Path,
              progress: Callable[[str], None] | None = None, atlas: list[Path] = (),
              stop: Callable[[], bool] = lambda: False, world: str | None = None,
              libraries: PolicyLibrary | None = None) -> BenchResult:  # fmt: skip
    """Run a scene in its world (or `world`, overriding it); the JSON-lines log goes to
    `out`/run-<time>.jsonl. `stop()` true (a signal) ends the run at the next tick with outcome
    "stopped", the summary written as for any ending. `libraries`: the policies, when already
    loaded (`load_libraries(structure, atlas)`, what is loaded otherwise)."""
    began = time.perf_counter()
    structure = scene.structure
    config = SimConfig(accel_noise=scene.accel_noise, gyro_noise=scene.gyro_noise, incline=scene.incline,
                       incline_direction=scene.incline_direction)  # fmt: skip
    world = world or scene.world
    if libraries is None:
        libraries = load_libraries(structure, atlas)  # before the rig: a bad library leaves nothing open
    robot = make_world(world, structure, scene.start, config)
    out.mkdir(parents=True, exist_ok=True)
    steps = steps or scene.steps
    rig, log = make_rig(hal, robot), None
    try:
        log = RunLog(claim_log_path(out, f"run-{time.strftime('%Y%m%d-%H%M%S')}-{hal}"))
        controller = Controller(structure, libraries, rig.actuators, rig.imu, log, robot.base,
                                ControllerConfig(goal=scene.goal, max_steps=steps))  # fmt: skip
    except BaseException:  # nothing is left open when the controller cannot start
        if log is not None:
            log.close()
        rig.close()
        raise
    log.write(0.0, "start", robot=structure.name, hal=hal, world=world, scene=scene.source, goal=list(scene.goal),
              steps=steps,
              base=list(structure.faces[robot.base].nodes))  # fmt: skip
    pending = list(scene.faults)
    reported, events = 0, []
    try:
        while controller.done is None and robot.time < TIME_PER_STEP * steps and not stop():
            ready = controller.machine.state is State.REST
            for fault in [f for f in pending if ready and controller.steps_attempted + 1 >= f.at_step]:
                pending.remove(fault)
                _inject(robot, fault)
                cable = None if fault.cable is None else cable_name(structure, fault.cable)
                log.write(robot.time, "injected", kind=fault.kind, at_step=fault.at_step, cable=cable)
                if progress:
                    progress(f"step {controller.steps_attempted + 1:2d}: injected before this step: "
                             f"{fault.kind}{'' if cable is None else ' ' + cable}")  # fmt: skip
            rig.advance(CONTROL_PERIOD)
            controller.tick(robot.time)
            for entry in controller.failures[len(events):]:
                events.append({"kind": entry["kind"], "label": describe_failure(entry), "at": controller.path[-1]})
                if progress:
                    progress(f"step {controller.steps_attempted:2d}: fault detected: {events[-1]['label']}")
            while progress and reported < len(controller.landings):
                landing = controller.landings[reported]
                reported += 1
                x, y = landing["gcom"]
                progress(f"step {controller.steps_attempted:2d}: landed on {landing['kind']:13s} {landing['face']} "
                         f"at ({x:+.3f}, {y:+.3f}) m{'  (chained)' if landing['chained'] else ''}")  # fmt: skip
        if controller.done is None:
            controller.done = "stopped" if stop() else "time limit"
    finally:
        summary = controller.summary()
        truth = robot.gcom_world()[:2]
        summary.update(simulated_seconds=robot.time, hal=hal, world=world, robot=structure.name, goal=list(scene.goal),
                       true_position=truth.tolist(),
                       odometry_error=float(np.linalg.norm(truth - np.array(summary["final_position"]))),
                       base_agrees=controller.base == robot.base,
                       landing_latency=landing_latency(controller.landings, [
                           {**entry, "nodes": list(structure.faces[entry["base"]].nodes)}
                           for entry in robot.history]))  # fmt: skip
        log.write(robot.time, "summary", **summary)
        log.close()
        refused = len(rig.refused_commands)
        rig.close()
    return BenchResult(summary, log.path, [landing["face"] for landing in controller.landings],
                       [landing["polygon_world"] for landing in controller.landings], controller.path,
                       time.perf_counter() - began, robot.time, refused, events)  # fmt: skip


def _inject(robot: Plant, fault: Fault) -> None:
    if fault.kind == "cable_break":
        robot.break_cable(fault.cable)
    elif fault.kind == "jam":
        robot.jam(fault.cable)
    elif fault.kind == "imu_dropout":
        robot.imu_dropout(fault.duration)
