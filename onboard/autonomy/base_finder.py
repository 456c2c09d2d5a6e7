"""Which face the robot stands on, from the IMU at rest (so a run config need not say `start`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from tensegrity_roll.hal.interfaces import ImuSample
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose


def resting_base(structure: Structure, shape: np.ndarray, samples: Sequence[ImuSample],
                 max_angle: float = math.radians(12), max_rate: float = 0.3) -> int | None:  # fmt: skip
    """The face (index) whose outward normal in the body frame of `shape` (N, 3) is closest to
    gravity averaged over the quiet samples (|ω| < `max_rate` rad/s); None when no sample is quiet
    or no face is within `max_angle` rad. The accelerometer reads specific force (+g upward)."""
    quiet = [np.asarray(s.accel, float) for s in samples if np.linalg.norm(s.gyro) < max_rate]
    if not quiet:
        return None
    mean = np.mean(quiet, axis=0)
    if np.linalg.norm(mean) < 1e-6:
        return None
    down = -mean / np.linalg.norm(mean)
    normals = np.array([pose.face_down(structure, shape, f) for f in range(len(structure.faces))])
    face = int(np.argmax(normals @ down))
    return face if math.acos(min(1.0, float(normals[face] @ down))) < max_angle else None
