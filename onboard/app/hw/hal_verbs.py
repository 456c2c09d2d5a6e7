"""`hw jog` and `hw calibrate`: through the HAL (activation, limits, rate limit, calibration applied).

Both activate the actuators (version check, LIMITS, first SETPOINT at the measured lengths) and
shut them down holding. Lengths in m, currents in A, times in s.
"""

from __future__ import annotations

import math
import time

import numpy as np
from tensegrity_roll.hal.calibration import Calibration, load_calibration, parse_calibration, save_calibration
from tensegrity_roll.hal.interfaces import RECOVERABLE, Actuators, HalError
from tensegrity_roll.hal.safety import Fault
from tensegrity_roll.onboard.app.cli_args import cable_name
from tensegrity_roll.onboard.app.hw.setup import HwSetup, open_actuators
from tensegrity_roll.onboard.app.wiring import start_hinted
from tensegrity_roll.onboard.core.atomic import writable_file
from tensegrity_roll.onboard.core.errors import DeviceFaultError, TensegrityError
from tensegrity_roll.onboard.model.structure import Structure

PERIOD = 0.02  # s
REACHED = 2e-4  # m
PASSING = frozenset({*RECOVERABLE, Fault.WATCHDOG})  # faults `Actuators.recover` clears once their cause ends


def _active(setup: HwSetup, calibration: Calibration | None = None) -> Actuators:
    """Configured and active actuators, with `calibration` instead of the config's if given."""
    actuators = open_actuators(setup, calibrated=calibration is None)
    if calibration is not None:
        actuators.calibration = calibration
    try:
        with start_hinted(setup.source):  # a port that cannot be opened: HalError, bad input
            actuators.configure()
        try:
            actuators.activate()
        except HalError as error:
            raise DeviceFaultError(f"activation failed: {error}") from None
    except BaseException:
        actuators.shutdown()
        raise
    return actuators


def _tick(next_tick: float) -> float:
    next_tick += PERIOD
    time.sleep(max(0.0, next_tick - time.monotonic()))
    return next_tick


def jog(setup: HwSetup, cable: int, metres: float, absolute: bool, timeout: float) -> dict:
    """Move one cable by `metres` (or to `metres` with `absolute`), rate-limited, within its limits.

    A refusal for a fault that clears when its cause ends (stale feedback, a lost heartbeat, a
    board's watchdog) waits for `Actuators.recover`, as the controller does; any other fault
    ends the jog."""
    if not math.isfinite(metres):
        raise TensegrityError(f"jog: {metres} is not a finite length")
    structure = setup.structure
    actuators = _active(setup)
    try:
        start = float(actuators.lengths()[cable])
        requested = metres if absolute else start + metres
        goal = min(max(requested, float(structure.d_min[cable])), float(structure.d_max[cable]))
        began = next_tick = time.monotonic()
        length, reached = start, False
        while time.monotonic() - began < timeout:
            actuators.recover()
            if actuators.command({cable: goal}).refused:
                blocking = set(actuators.faults.active)
                if not blocking or blocking - PASSING:
                    break
            length = float(actuators.read()[cable].length)
            if abs(length - goal) < REACHED:
                reached = True
                break
            next_tick = _tick(next_tick)
        faults = sorted(actuators.faults.active)
    finally:
        actuators.shutdown()
    return {"cable": cable, "name": cable_name(structure, cable), "start_m": round(start, 5),
            "requested_m": round(requested, 5),
            "goal_m": round(goal, 5), "clamped_to_limits": abs(goal - requested) > 1e-12,
            "final_m": round(length, 5), "reached": reached, "seconds": round(time.monotonic() - began, 3),
            "faults": faults}  # fmt: skip


def calibrate(setup: HwSetup, out: str | None, references: dict[int, float], zero_tension: bool,
              seconds: float) -> dict:  # fmt: skip
    """Average `seconds` of feedback; set length offsets so that each referenced cable reads its
    measured length (m), and, with `zero_tension`, every current zero to the mean current (cables
    unloaded). Writes the calibration file atomically (checked writable before the bus is
    opened) and returns what changed."""
    structure = setup.structure
    if not references and not zero_tension:
        raise TensegrityError("calibrate: give --length CABLE=METRES and/or --zero-tension")
    path = writable_file(out or setup.calibration or "calibration.yaml", "--out" if out else "calibration")
    old = (load_calibration(path, structure.name, structure.n_cables) if path.is_file()
           else Calibration.identity(structure.n_cables))  # fmt: skip
    actuators = _active(setup, old)  # measured in the file's own terms
    lengths, currents = [], []
    try:
        actuators.hold()  # nothing moves while measuring (and HOLDING needs no SETPOINTs)
        next_tick = began = time.monotonic()
        while time.monotonic() - began < seconds or not lengths:
            states = actuators.read()
            lengths.append([s.length for s in states])
            currents.append([s.current for s in states])
            next_tick = _tick(next_tick)
    finally:
        actuators.shutdown()
    measured, current = np.mean(lengths, axis=0), np.mean(currents, axis=0)
    new = Calibration(old.length_offset.copy(), old.current_zero.copy())
    changes = []
    for cable, reference in sorted(references.items()):
        new.length_offset[cable] = old.length_offset[cable] + reference - measured[cable]
        changes.append({"cable": cable, "name": cable_name(structure, cable),
                        "length_offset_m": [round(float(old.length_offset[cable]), 6),
                                            round(float(new.length_offset[cable]), 6)]})  # fmt: skip
    if zero_tension:
        new.current_zero = old.current_zero + current
        changes.append({"cable": "all", "current_zero_a": [round(float(v), 4) for v in new.current_zero]})
    parse_calibration(new.to_dict(structure.name), structure.name, structure.n_cables, f"calibration {path}")
    save_calibration(path, new, structure.name)
    return {"file": str(path), "samples": len(lengths), "changes": changes}


def jog_text(report: dict, structure: Structure) -> str:
    """`jog`'s report for a person: the cable by name, labelled lengths in m, what happened."""
    cable = report["cable"]
    lines = [f"jog cable {report['name']}: start {report['start_m']:.5f} m, goal {report['goal_m']:.5f} m, "
             f"final {report['final_m']:.5f} m"]  # fmt: skip
    if report["clamped_to_limits"]:
        lines.append(f"  requested {report['requested_m']:.5f} m is outside the cable's limits "
                     f"[{structure.d_min[cable]:g}, {structure.d_max[cable]:g}] m: the goal is clamped to them")
    arrived = "arrived" if report["reached"] else "did NOT arrive"
    faults = ", ".join(report["faults"]) or "none"
    lines.append(f"  {arrived} after {report['seconds']:.2f} s, then held; faults: {faults}")
    return "\n".join(lines)


def calibrate_text(report: dict, structure: Structure) -> str:
    """`calibrate`'s report for a person: the file, then each change labelled, in m and A."""
    lines = [f"calibration written to {report['file']} ({report['samples']} feedback samples averaged)"]
    for change in report["changes"]:
        if "length_offset_m" in change:
            before, after = change["length_offset_m"]
            lines.append(f"  cable {change['name']}: length offset {before:+.6f} m -> {after:+.6f} m")
        else:
            zeros = [f"{cable_name(structure, c)} {v:+.4f}" for c, v in enumerate(change["current_zero_a"])]
            lines.append("  tension-sensor current zeros, A:")
            lines += ["    " + ", ".join(zeros[k : k + 6]) for k in range(0, len(zeros), 6)]
    return "\n".join(lines)
