"""Robust evaluation: a step's h under a batch of perturbed models, in one batched relaxation.

A policy that tips with h = −0.6 mm in the nominal model may not tip on the robot. Each policy is
evaluated under K perturbed models (`ModelError`, drawn once from a seeded generator, so every
evaluation sees the same models):

* **partial deformation** — each sample commands neutral + f × (policy − neutral) with
  f ~ U(1 − `deformation`, 1) (0 by default; `SWEEP` takes the dynamic world's sweep, 0.6–1.0);
* **wire quantisation** — every sample commands the lengths rounded to the setpoint step of the
  wire protocols (`WIRE_STEP`, 10 µm, as hal/wire's LSB; a test checks they agree);
* **actuator error** — each actuator reaches its command ± `actuator` m (uniform, independent);
* **cable stiffness** — each cable's stiffness × (1 ± `stiffness`) (uniform). In the relaxation
  this is the equivalent slack-length change −ε·e (e the cable's nominal stretch): the same
  tension at the nominal shape, exact to first order in ε × the shape change;
* **rod length** — every rod × (1 ± `rod_length`) (one factor per sample: rods cut from one
  stock). A structure with rods × s and slack lengths × s is the nominal one scaled by s, so the
  sample relaxes with slack lengths ÷ s and its shape is scaled back by s;
* **node masses and payload** — each node mass × (1 ± `node_mass`), and the centre of mass
  moved by a payload offset of `payload_offset` m in a random direction (body frame).

The robust h is the worst (largest) effective h over the nominal and the K samples
(`stability.effective_heuristic`: the resting facet, the competing edges), +inf for a sample
that does not reach equilibrium or lands on the wrong kind of face; with `quantile` < 1 it is
that quantile of the samples instead. h ≤ 0 in every sample means the step is taken whichever of
these models is the true one. Shapes: P policies × K samples are relaxed as one batch of P·K.
Imports numpy and the standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium, RelaxSettings
from tensegrity_roll.onboard.physics.relax import relax

WIRE_STEP = 1e-5  # m: the length setpoint LSB of the CAN and serial protocols (hal/wire)
ROBUST_RELAX = RelaxSettings(tol=1e-4, check_rigidity=False)


@dataclass(frozen=True)
class ModelError:
    """How far the true robot may be from the model (half-widths of uniform draws, SI)."""

    stiffness: float = 0.10  # relative, per cable
    rod_length: float = 0.01  # relative, all rods together
    node_mass: float = 0.10  # relative, per node
    payload_offset: float = 0.005  # m, centre-of-mass offset (random direction)
    actuator: float = 1.0e-3  # m, per actuator
    wire_step: float = WIRE_STEP  # m; 0 for no quantisation
    deformation: float = 0.0  # the policy is executed to a fraction U(1 − this, 1) of its change
    samples: int = 16  # K perturbed models (the nominal is evaluated too)
    seed: int = 0
    quantile: float = 1.0  # 1: the worst case; below 1, that quantile of the samples

    def as_dict(self) -> dict:
        return dict(vars(self))


# the perturbations of `tensegrity robustness`'s sweep (tools/robustness.py: stiffness and masses
# ±10 %, actuator error 2 mm (1 σ there, ±2 mm here), deformation fraction 0.6–1.0), for the
# shipped libraries
SWEEP = ModelError(actuator=2e-3, deformation=0.4, samples=24)


@dataclass(frozen=True, eq=False)
class Draws:
    """The K perturbed models: relative stiffness and rod errors, mass factors, offsets, actuator errors."""

    stiffness: np.ndarray  # (K, C) ε
    rod_scale: np.ndarray  # (K,) s
    masses: np.ndarray  # (K, N) kg
    offset: np.ndarray  # (K, 3) m
    actuator: np.ndarray  # (K, C) m
    fraction: np.ndarray  # (K,) of the policy's change from the neutral


@lru_cache(maxsize=32)
def draws(structure: Structure, error: ModelError) -> Draws:
    """The (cached) perturbed models of `error` for `structure`."""
    rng = np.random.default_rng(error.seed)
    k, c, n = error.samples, structure.n_cables, structure.n_nodes
    direction = rng.normal(size=(k, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return Draws(
        stiffness=rng.uniform(-error.stiffness, error.stiffness, (k, c)),
        rod_scale=1.0 + rng.uniform(-error.rod_length, error.rod_length, k),
        masses=structure.masses * (1.0 + rng.uniform(-error.node_mass, error.node_mass, (k, n))),
        offset=error.payload_offset * direction,
        actuator=rng.uniform(-error.actuator, error.actuator, (k, c)),
        fraction=1.0 - rng.uniform(0.0, error.deformation, k),
    )


@dataclass
class RobustH:
    """Nominal and robust h of P policies (m); `samples` (P, K) the effective h of each model."""

    nominal: np.ndarray  # (P,)
    robust: np.ndarray  # (P,)
    samples: np.ndarray  # (P, K)


def quantise(lengths: np.ndarray, step: float) -> np.ndarray:
    """Lengths (m) as the wire carries them: rounded to `step` (unchanged for step 0)."""
    return lengths if step <= 0 else np.round(lengths / step) * step


def robust_heuristic(
    structure: Structure, nominal: Equilibrium, choice: stability.StepChoice, error: ModelError,
    *, broken: list[int] | None = None, jammed: dict[int, float] | None = None,
) -> RobustH:
    """Nominal and robust h of the steps `choice` (one row, or one row per policy) for the P
    nominal equilibria `nominal` (their actuation, shapes and stretches are the centre of the
    perturbation). Broken cables stay broken; a jammed actuator keeps its length (its cable's
    stiffness is still uncertain)."""
    broken = sorted(set(broken or []))
    frozen = np.zeros(structure.n_cables, dtype=bool)
    frozen[broken] = True
    frozen[list(jammed or {})] = True
    rows = np.broadcast_to(choice.rows, (nominal.batch,)) if choice.rows.size == 1 else choice.rows
    model = draws(structure, error)
    p, k = nominal.batch, error.samples
    slack = nominal.actuation + structure.springs_per_cable * structure.rest_length  # (P, C)
    stretch = np.maximum(nominal.cable_lengths - slack, 0.0)
    change = np.where(frozen, 0.0, nominal.actuation - structure.d_neutral)[:, None, :]
    executed = nominal.actuation[:, None, :] - (1.0 - model.fraction[None, :, None]) * change  # (P, K, C)
    commanded = np.where(frozen, executed, quantise(executed, error.wire_step))
    actuation = commanded + np.where(frozen, 0.0, model.actuator)[None]
    actuation = actuation - model.stiffness[None] * stretch[:, None, :]
    actuation = np.clip(actuation, 0.0, None)
    scale = model.rod_scale[None, :, None]
    rest = structure.springs_per_cable * structure.rest_length
    relaxed_actuation = np.maximum((actuation + rest) / scale - rest, 0.0)
    start = nominal.positions[:, None] / model.rod_scale[None, :, None, None]
    result = relax(structure, relaxed_actuation.reshape(p * k, -1),
                   start=start.reshape(p * k, structure.n_nodes, 3), broken=broken, settings=ROBUST_RELAX)  # fmt: skip
    positions = result.positions * np.tile(model.rod_scale, p)[:, None, None]
    weights = model.masses / model.masses.sum(axis=1, keepdims=True)
    com = np.einsum("kn,pknd->pkd", weights, positions.reshape(p, k, -1, 3)) + model.offset[None]
    sample_rows = np.repeat(rows, k)
    h = _row_heuristic(structure, positions, sample_rows, com.reshape(p * k, 3), choice.landing_kind)
    h = np.where(result.converged, h, np.inf).reshape(p, k)
    h_nominal = _row_heuristic(structure, nominal.positions, np.asarray(rows), None, choice.landing_kind)
    h_nominal = np.where(nominal.converged, h_nominal, np.inf)
    if error.quantile >= 1.0:
        spread = h.max(axis=1)
    else:
        spread = np.quantile(np.where(np.isfinite(h), h, 1e9), error.quantile, axis=1)
        spread = np.where(spread >= 1e9, np.inf, spread)
    return RobustH(nominal=h_nominal, robust=np.maximum(h_nominal, spread), samples=h)


def _row_heuristic(structure: Structure, positions: np.ndarray, rows: np.ndarray, com: np.ndarray | None,
                   landing_kind: str | None) -> np.ndarray:  # fmt: skip
    """(B,) effective h of shape b over step rows[b], +inf where it lands on the wrong kind."""
    unique, inverse = np.unique(rows, return_inverse=True)
    frame = stability.base_support(structure, positions, unique)
    h = stability.effective_heuristic(structure, positions, unique, com=com, frame=frame)
    h = h[np.arange(rows.size), inverse]
    if landing_kind is not None:
        faces = stability.landing_of(structure, positions, rows, frame)
        h = np.where(stability.landing_kinds(structure, landing_kind)[faces], h, np.inf)
    return h
