"""Generated spheres (tools/robotgen.py): valid robot files that relax to rigid equilibria."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
from tensegrity_roll.onboard.model.structure import structure_from_dict
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.tools.robotgen import sphere


def test_a_generated_sphere_relaxes_to_a_rigid_equilibrium():
    structure = structure_from_dict(sphere(10))
    assert structure.n_rods == 10 and structure.n_nodes == 20
    assert not {frozenset(map(int, c)) for c in structure.cables} & {frozenset(map(int, r)) for r in structure.rods}
    lengths = np.tile(structure.d_neutral, (3, 1))
    lengths[1:, :4] = structure.d_min[:4]
    result = relax(structure, lengths)
    assert result.status == ["converged"] * 3
    assert np.all(result.min_stiffness > 0)


def test_too_few_rods_is_a_clear_error():
    out = subprocess.run([sys.executable, "-m", "tensegrity_roll.tools.robotgen", "sphere", "--rods", "2"],
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 2 and "--rods must be at least 3" in out.stderr and "Traceback" not in out.stderr
