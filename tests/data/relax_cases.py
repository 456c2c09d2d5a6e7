"""The relaxation cases pinned by tests/test_relax_reference.py, and the script that stores them.

`python tests/data/relax_cases.py` writes `relax_reference.npz` (cable lengths, statuses) from the
code checked out. The stored file was written at commit a586104, before the speed work of issue
16, so the test shows the faster kernel gives the same answers (cable lengths within 1e-9 m).
Cases are solved at a tight tolerance (1e-10 N) so that the answer, not the path, is compared.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).with_name("relax_reference.npz")
TIGHT = 1e-10  # N


def cases() -> dict[str, tuple[str, np.ndarray, dict]]:
    """{case: (robot, actuations (B, C) m, relax keyword arguments)}."""
    from tensegrity_roll.onboard.model.robot_files import load_robot

    out = {}
    rng = np.random.default_rng(16)
    for robot, high in (("six-rod", None), ("twelve-rod", 0.14)):
        structure = load_robot(robot)
        lengths = np.tile(structure.d_neutral, (6, 1))
        top = structure.d_max if high is None else np.full(structure.n_cables, high)
        for row in lengths[1:]:
            chosen = rng.choice(structure.n_cables, 6, replace=False)
            row[chosen] = rng.uniform(structure.d_min[chosen], top[chosen])
        out[f"{robot}/batch"] = (robot, lengths, {})
        out[f"{robot}/single"] = (robot, lengths[3:4], {})
    six = load_robot("six-rod")
    out["six-rod/broken"] = ("six-rod", six.d_neutral[None, :], {"broken": [six.cable_index(0, 8)]})
    out["six-rod/jammed"] = ("six-rod", six.d_neutral[None, :], {"jammed": {3: 0.22}})
    return out


def solve_all(tol: float = TIGHT) -> dict[str, np.ndarray]:
    """{case/cable_lengths: (B, C) m, case/status: (B,) str} for every case."""
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax

    stored = {}
    for case, (robot, lengths, options) in cases().items():
        result = relax(load_robot(robot), lengths, settings=RelaxSettings(tol=tol), **options)
        stored[f"{case}/cable_lengths"] = result.cable_lengths
        stored[f"{case}/status"] = np.array(result.status)
    return stored


if __name__ == "__main__":
    np.savez_compressed(REFERENCE, **solve_all())
    print(f"wrote {REFERENCE}")
