"""Multigeneration Monte Carlo search for actuation policies (paper, "MGMC-based learning method").

Generation 1 samples every free actuator uniformly in [d_min, d_max]; generation j samples
uniformly in [d*_{j-1} − δd, d*_{j-1} + δd] clipped to the limits, around the previous
generation's best. Each sample is relaxed (batched; generation 1 from the neutral shape, later
ones warm-started from the previous best shape) and scored with the heuristic (the minimum over
every polygon of the step's base kind and its qualifying edges, or one given base and edge).
Samples that do not reach a verified equilibrium score +inf.

With `robust` (a `ModelError`), the best few samples of each generation (`robust_top`, by score)
are also evaluated under the perturbed models (`onboard.physics.robust`) and the one with the
least robust h leads the next generation and is kept; the result reports both h. `margin` (m)
is what the caller asks of the result's objective (robust h, or h): `meets_margin`.

With `hold` (m), a sample that tips (h ≤ 0) but whose shape would not rest on its landing face with
at least that margin under its weight (`onboard.physics.landing_hold`) scores hold − its margin
(> 0): it ranks after every sample that tips and holds, by how far it is from holding. With `roll`
(m), likewise for the roll margin (`landing_hold.roll_margin`: the held shape's centre of mass must
rise that much more to roll on over the far side of its landing face than it fell from its rotation
edge); with both, the larger shortfall counts.

Reproducible: every sample is drawn in the calling process from `numpy.random.default_rng(seed)`,
so the result does not depend on the number of workers. Parallel over any
`concurrent.futures.Executor` (chunks of each generation). Workstation tool.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import ground, landing_hold, stability
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax
from tensegrity_roll.onboard.physics.robust import ModelError, robust_heuristic


@dataclass(frozen=True)
class MgmcSettings:
    """Generations × samples, neighbourhood half-width δd (m), seed, relaxation tolerance (N)."""

    generations: int = 30
    samples: int = 500
    delta: float = 0.01
    seed: int = 0
    tol: float = 1e-6
    energy_weight: float = 0.0  # m/J: score = h + weight × energy; 0 is the paper's plain h
    h_target: float | None = None  # m: once samples reach h ≤ target, the least energy wins
    margin: float = 0.0  # m: the objective asked for is ≤ −margin
    robust: ModelError | None = None
    robust_top: int = 8  # samples per generation evaluated under the perturbed models
    gravity: ground.Gravity | None = None  # h judged on the shapes resting on their base under weight
    hold: float | None = None  # m: a tipping sample must rest on its landing face by this much
    roll: float | None = None  # m: a tipping sample's roll margin (`landing_hold.roll_margin`) at least this

    def as_dict(self) -> dict:
        found = {"generations": self.generations, "samples": self.samples, "delta": self.delta,
                 "seed": self.seed, "tol": self.tol, "energy_weight": self.energy_weight,
                 "h_target": self.h_target, "margin": self.margin}  # fmt: skip
        if self.robust is not None:
            found["robust"] = {**self.robust.as_dict(), "top": self.robust_top}
        if self.gravity is not None:
            found["gravity"] = dict(vars(self.gravity))
        if self.hold is not None:
            found["hold"] = self.hold
        if self.roll is not None:
            found["roll"] = self.roll
        return found

    def score(self, h: np.ndarray, energy: np.ndarray, held: np.ndarray | None = None,
              rolled: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """Lower is better: h (+ weight × energy), or, under an h target, energy among those that
        meet it (offset below every sample that does not); with `hold`, a tipping sample whose hold
        margin `held` (m) is short of it scores hold − held; with `roll`, likewise for its roll
        margin `rolled` (m)."""
        score = h + self.energy_weight * energy
        if self.h_target is not None:
            score = np.where(h <= self.h_target, energy - 1e6, score)
        for target, margin in ((self.hold, held), (self.roll, rolled)):
            if target is not None and margin is not None:
                short = (h <= 0) & (margin < target)
                score = np.where(short, np.maximum(score, target - margin), score)
        return score


@dataclass
class MgmcResult:
    lengths: np.ndarray  # (C,) m
    heuristic: float  # m
    row: int  # step-table row
    base: int
    edge: tuple[int, int]
    landing: int
    energy: float  # J above the neutral
    evaluations: int
    seconds: float
    history: list[dict] = field(default_factory=list)  # per generation: min, mean, std, feasible
    positions: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (N, 3) best shape
    robust_heuristic: float | None = None  # m, with `robust`
    margin: float = 0.0

    @property
    def meets_margin(self) -> bool:
        objective = self.heuristic if self.robust_heuristic is None else self.robust_heuristic
        return objective <= -self.margin


def score_chunk(
    structure: Structure, lengths: np.ndarray, start: np.ndarray, choice: stability.StepChoice,
    broken: list[int], tol: float, gravity: ground.Gravity | None = None, hold: bool = False, roll: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Relax a chunk of samples; (h, best step row, energy, positions, hold margin, roll margin) per
    sample (with `gravity`, h of the shapes resting on their base under weight; the hold margin,
    with `hold`, and the roll margin, with `roll`, of the samples that tip, else +inf). Runs in workers."""
    result = relax(structure, lengths, start=start, broken=broken, settings=RelaxSettings(tol=tol))
    h, best, result = ground.best_step(structure, result, choice, gravity, broken=broken, tol=tol)
    h = np.where(result.converged, h, np.inf)
    held, rolled = np.full(h.shape, np.inf), np.full(h.shape, np.inf)
    tips = np.flatnonzero(h <= 0)
    if hold and tips.size:
        held[tips] = landing_hold.hold_margin(structure, result.take(tips), best[tips], landing_hold.HOLD_GRAVITY,
                                              broken=broken, tol=tol)  # fmt: skip
    if roll and tips.size:
        rolled[tips] = landing_hold.roll_margin(structure, result.positions[tips], best[tips])
    return h, best, result.energy, result.positions, held, rolled


def _progress(generation: int, total: int, best: float, started: float) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\rMGMC generation {generation}/{total}  best h {best:+.5f} m  "
                         f"{time.perf_counter() - started:6.1f} s")  # fmt: skip
        if generation == total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def mgmc(
    structure: Structure,
    choice: stability.StepChoice,
    settings: MgmcSettings,
    *,
    executor: Executor | None = None,
    workers: int = 1,
    broken: list[int] | None = None,
    jammed: dict[int, float] | None = None,
    progress: Callable[[int, int, float, float], None] | None = _progress,
    initial: np.ndarray | None = None,
) -> MgmcResult:
    """Run MGMC; `executor` (with `workers` chunks per generation) parallelises the relaxations.

    `initial` (C,) m, e.g. a greedy policy: generation 1 samples around it (±δd, itself included)
    instead of uniformly over the limits.
    """
    started = time.perf_counter()
    broken = sorted(set(broken or []))
    jammed = dict(jammed or {})
    rng = np.random.default_rng(settings.seed)
    free = np.array([c for c in range(structure.n_cables) if c not in broken and c not in jammed], dtype=np.intp)
    low, high = structure.d_min[free], structure.d_max[free]
    template = structure.d_neutral.astype(float).copy()
    for cable, value in jammed.items():
        template[cable] = value
    neutral = relax(structure, template, broken=broken, settings=RelaxSettings(tol=settings.tol))
    start = neutral.positions[0]
    best_h, best_lengths, best_row, best_positions = np.inf, template.copy(), int(choice.rows[0]), start
    best_score = np.inf
    centre = None if initial is None else np.asarray(initial, dtype=float)[free]
    history = []
    for generation in range(1, settings.generations + 1):
        if centre is None:
            draws = rng.uniform(low, high, size=(settings.samples, free.size))
        else:
            draws = np.clip(rng.uniform(centre - settings.delta, centre + settings.delta,
                                        size=(settings.samples, free.size)), low, high)  # fmt: skip
        if generation == 1 and centre is not None:
            draws[0] = centre
        lengths = np.tile(template, (settings.samples, 1))
        lengths[:, free] = draws
        h, rows, energy, positions, held, rolled = _score(
            structure, lengths, start, choice, broken, settings.tol, executor, workers, settings.gravity,
            settings.hold is not None, settings.roll is not None,
        )
        finite = h[np.isfinite(h)]
        score = settings.score(h, energy - neutral.energy[0], held, rolled)
        k = int(np.argmin(score))
        if settings.robust is not None and np.isfinite(h[k]):
            k, robust = _most_robust(structure, lengths, positions, rows, score, choice, broken, jammed, settings)
            score = score.copy()
            score[k] = robust  # the generation's leader and the run's best are ranked by robust h
        history.append({
            "generation": generation,
            "min": float(finite.min()) if finite.size else None,
            "best_score": float(score[k]) if np.isfinite(score[k]) else None,
            "mean": float(finite.mean()) if finite.size else None,
            "std": float(finite.std()) if finite.size else None,
            "feasible": int((finite <= 0).sum()),
            "valid": int(finite.size),
        })  # fmt: skip
        if np.isfinite(h[k]):
            centre = draws[k]
            start = positions[k]
            if score[k] < best_score:
                best_score = float(score[k])
                best_h, best_lengths, best_row, best_positions = float(h[k]), lengths[k], int(rows[k]), positions[k]
        if progress:
            progress(generation, settings.generations, best_h, started)
    return _finish(structure, best_h, best_lengths, best_row, best_positions, neutral.energy[0], broken,
                   settings, history, started, choice, jammed)  # fmt: skip


def _most_robust(
    structure: Structure, lengths: np.ndarray, positions: np.ndarray, rows: np.ndarray, score: np.ndarray,
    choice: stability.StepChoice, broken: list[int], jammed: dict[int, float], settings: MgmcSettings,
) -> tuple[int, float]:
    """(sample index, robust h) of the most robust of the generation's best `robust_top` samples."""
    top = [int(j) for j in np.argsort(score, kind="stable")[: settings.robust_top] if np.isfinite(score[j])]
    nominal = relax(structure, lengths[top], start=positions[top], broken=broken,
                    settings=RelaxSettings(tol=settings.tol, check_rigidity=False))  # fmt: skip
    steps = stability.StepChoice(rows[top], choice.step_type, choice.landing_kind)
    assert settings.robust is not None
    robust = robust_heuristic(structure, nominal, steps, settings.robust, broken=broken, jammed=jammed).robust
    best = int(np.argmin(robust))
    return top[best], float(robust[best])


def _score(
    structure: Structure, lengths: np.ndarray, start: np.ndarray, choice: stability.StepChoice, broken: list[int],
    tol: float, executor: Executor | None, workers: int, gravity: ground.Gravity | None = None, hold: bool = False,
    roll: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if executor is None or workers <= 1:
        return score_chunk(structure, lengths, start, choice, broken, tol, gravity, hold, roll)
    chunks = np.array_split(np.arange(lengths.shape[0]), workers)
    futures = [executor.submit(score_chunk, structure, lengths[c], start, choice, broken, tol, gravity, hold, roll)
               for c in chunks]  # fmt: skip
    parts = [f.result() for f in futures]
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(6))  # type: ignore[return-value]


def _finish(
    structure: Structure, h: float, lengths: np.ndarray, row: int, positions: np.ndarray,
    neutral_energy: float, broken: list[int], settings: MgmcSettings, history: list[dict], started: float,
    choice: stability.StepChoice, jammed: dict[int, float],
) -> MgmcResult:
    check = relax(structure, lengths, start=positions, broken=broken, settings=RelaxSettings(tol=settings.tol))
    table = stability.step_table(structure)
    landed = stability.landing(structure, check.positions, np.array([row]))
    robust = None
    if settings.robust is not None:
        single = stability.StepChoice(np.array([row]), choice.step_type, choice.landing_kind)
        robust = float(robust_heuristic(structure, check, single, settings.robust, broken=broken,
                                        jammed=jammed).robust[0])  # fmt: skip
    return MgmcResult(
        lengths=np.asarray(lengths, dtype=float),
        heuristic=h,
        row=row,
        base=int(table.base[row]),
        edge=(int(table.a[row]), int(table.b[row])),
        landing=int(landed.face[0, 0]),
        energy=float(check.energy[0] - neutral_energy),
        evaluations=settings.generations * settings.samples,
        seconds=time.perf_counter() - started,
        history=history,
        positions=check.positions[0],
        robust_heuristic=robust,
        margin=settings.margin,
    )
