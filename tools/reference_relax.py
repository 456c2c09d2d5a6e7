"""A plain per-element dynamic relaxation, as the paper's MATLAB description reads (reference only).

The same method as `onboard.relax` — kinetic damping, tension-only cables, rods held by
projection, the same fictitious mass rule — written node by node and cable by cable with Python
loops and no batching or Newton polish. It exists so that benchmark ratios mean the same on any
machine; it is not used by the package.
"""

from __future__ import annotations

import math

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure


def reference_relax(structure: Structure, lengths: list[float], start: list[list[float]] | None = None,
                    tol: float = 1e-6, max_iterations: int = 100_000,
                    mass_factor: float = 0.8) -> tuple[list, int]:  # fmt: skip
    """(positions as lists, iterations) for one actuation vector."""
    x = [list(map(float, p)) for p in (start if start is not None else structure.positions)]
    v = [[0.0, 0.0, 0.0] for _ in x]
    cables = [(int(i), int(j)) for i, j in structure.cables]
    rods = [(int(i), int(j), float(length))
            for (i, j), length in zip(structure.rods, structure.rod_lengths, strict=True)]  # fmt: skip
    keff = [float(k) / float(n) for k, n in zip(structure.stiffness, structure.springs_per_cable, strict=True)]
    rest = [float(d) + float(n) * float(l0)
            for d, n, l0 in zip(lengths, structure.springs_per_cable, structure.rest_length, strict=True)]  # fmt: skip
    nodal = [0.0] * len(x)
    for c, (i, j) in enumerate(cables):
        nodal[i] += keff[c]
        nodal[j] += keff[c]
    mass = mass_factor * max(nodal) * 1.05
    kinetic_before = 0.0
    for iteration in range(max_iterations):
        force = [[0.0, 0.0, 0.0] for _ in x]
        for c, (i, j) in enumerate(cables):
            d = [x[j][k] - x[i][k] for k in range(3)]
            length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            tension = keff[c] * (length - rest[c]) if length > rest[c] else 0.0
            for k in range(3):
                force[i][k] += tension * d[k] / length
                force[j][k] -= tension * d[k] / length
        worst = 0.0
        for i, j, length in rods:
            e = [(x[j][k] - x[i][k]) / length for k in range(3)]
            mu = 0.5 * sum((force[i][k] - force[j][k]) * e[k] for k in range(3))
            for k in range(3):
                force[i][k] -= mu * e[k]
                force[j][k] += mu * e[k]
            worst = max(worst, sum(f * f for f in force[i]), sum(f * f for f in force[j]))
        if worst <= tol * tol:
            return x, iteration
        kinetic = 0.0
        for n in range(len(x)):
            for k in range(3):
                v[n][k] += force[n][k] / mass
        for i, j, length in rods:
            e = [(x[j][k] - x[i][k]) / length for k in range(3)]
            along = 0.5 * sum((v[j][k] - v[i][k]) * e[k] for k in range(3))
            for k in range(3):
                v[i][k] += along * e[k]
                v[j][k] -= along * e[k]
        kinetic = sum(c * c for row in v for c in row)
        if kinetic < kinetic_before:
            v = [[0.5 * force[n][k] / mass for k in range(3)] for n in range(len(x))]
            kinetic = sum(c * c for row in v for c in row)
        kinetic_before = kinetic
        for n in range(len(x)):
            for k in range(3):
                x[n][k] += v[n][k]
        for i, j, length in rods:
            d = [x[j][k] - x[i][k] for k in range(3)]
            now = math.sqrt(sum(c * c for c in d))
            for k in range(3):
                shift = 0.5 * (now - length) / now * d[k]
                x[i][k] += shift
                x[j][k] -= shift
    return x, max_iterations


def numpy_reference_relax(structure: Structure, lengths: np.ndarray, start: np.ndarray | None = None,
                          tol: float = 1e-6, max_iterations: int = 100_000,
                          mass_factor: float = 0.8) -> tuple[np.ndarray, int]:  # fmt: skip
    """(positions (N, 3) m, iterations): the same method written as plain numpy for one shape.

    What a user would write with numpy and no further effort: whole-array expressions per step,
    an incidence matrix for the cables, fancy indexing for the rods, no batching, no buffers, no Newton polish.
    """
    x = np.array(structure.positions if start is None else start, dtype=float)
    v = np.zeros_like(x)
    i, j = structure.cables[:, 0], structure.cables[:, 1]
    a, b = structure.rods[:, 0], structure.rods[:, 1]
    keff = structure.stiffness / structure.springs_per_cable
    rest = np.asarray(lengths, dtype=float) + structure.springs_per_cable * structure.rest_length
    incidence = np.zeros((len(structure.cables), len(x)))  # (C, N): -1 at i, +1 at j
    incidence[np.arange(len(i)), i] = -1.0
    incidence[np.arange(len(j)), j] = 1.0
    nodal = keff @ np.abs(incidence)
    mass = mass_factor * nodal.max() * 1.05
    kinetic_before = 0.0
    for iteration in range(max_iterations):
        d = incidence @ x
        length = np.linalg.norm(d, axis=1)
        tension = keff * np.maximum(length - rest, 0.0)
        force = -incidence.T @ ((tension / length)[:, None] * d)
        e = (x[b] - x[a]) / structure.rod_lengths[:, None]
        mu = 0.5 * np.sum((force[a] - force[b]) * e, axis=1)
        force[a] -= mu[:, None] * e
        force[b] += mu[:, None] * e
        if np.max(np.sum(force * force, axis=1)) <= tol * tol:
            return x, iteration
        v += force / mass
        along = 0.5 * np.sum((v[b] - v[a]) * e, axis=1)
        v[a] += along[:, None] * e
        v[b] -= along[:, None] * e
        kinetic = np.sum(v * v)
        if kinetic < kinetic_before:
            v = 0.5 * force / mass
            kinetic = np.sum(v * v)
        kinetic_before = kinetic
        x += v
        d = x[b] - x[a]
        now = np.linalg.norm(d, axis=1)
        shift = (0.5 * (now - structure.rod_lengths) / now)[:, None] * d
        x[a] += shift
        x[b] -= shift
    return x, max_iterations
