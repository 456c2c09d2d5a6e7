"""What a relaxed shape does on one base: h of every base edge, the edge it tips over first, where it
lands, its energy and the facet it rests on. The numbers behind `tensegrity evaluate`.

All lengths m, energies J; node and cable indices 0-based.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.equilibrium import Equilibrium


@dataclass(frozen=True)
class EdgeReport:
    axis: tuple[int, int]
    h: float  # m, signed distance of the GCoM from the edge, positive inside the base
    effective_h: float  # m, max(h, h − h_other): ≤ 0 exactly when the robot tips over this edge
    landing: tuple[int, ...] | None  # the face it would land on, by its nodes
    landing_kind: str | None


@dataclass(frozen=True)
class StepReport:
    base: tuple[int, ...]
    base_kind: str
    edges: tuple[EdgeReport, ...]  # every edge of the base, in the base's order
    first: int  # index into edges of the edge with the smallest h (the one crossed first)
    resting_facet: tuple[int, ...]  # the base itself, or the hull triangle of a non-planar quad
    energy: float  # J, elastic energy of the shape

    @property
    def tips(self) -> bool:
        """The robot tips over the first edge (its h ≤ 0)."""
        return self.edges[self.first].h <= 0

    def as_dict(self) -> dict:
        return {
            "base": list(self.base),
            "base_kind": self.base_kind,
            "edges": [{"axis": list(e.axis), "h": e.h, "effective_h": e.effective_h,
                       "landing": None if e.landing is None else list(e.landing), "landing_kind": e.landing_kind}
                      for e in self.edges],
            "first_edge": list(self.edges[self.first].axis),
            "tips": self.tips,
            "landing": None if self.edges[self.first].landing is None else list(self.edges[self.first].landing),
            "landing_kind": self.edges[self.first].landing_kind,
            "resting_facet": list(self.resting_facet),
            "energy": self.energy,
        }  # fmt: skip


def step_report(structure: Structure, shape: Equilibrium, base: int) -> StepReport:
    """The report for the first shape of `shape` standing on face `base`."""
    table = stability.step_table(structure)
    rows = np.flatnonzero(table.base == base)
    positions = shape.positions[:1]
    h = stability.heuristic(structure, positions, rows)[0]
    effective = stability.effective_heuristic(structure, positions, rows)[0]
    landed = stability.landing(structure, positions, rows).face[0]
    edges = tuple(
        EdgeReport(axis=(int(table.a[s]), int(table.b[s])), h=float(h[k]), effective_h=float(effective[k]),
                   landing=tuple(structure.faces[landed[k]].nodes) if landed[k] >= 0 else None,
                   landing_kind=structure.faces[landed[k]].kind if landed[k] >= 0 else None)
        for k, s in enumerate(rows)
    )  # fmt: skip
    return StepReport(base=tuple(structure.faces[base].nodes), base_kind=structure.faces[base].kind, edges=edges,
                      first=int(np.argmin(h)), resting_facet=_resting_facet(structure, positions, rows),
                      energy=float(shape.energy[0]))  # fmt: skip


def _resting_facet(structure: Structure, positions: np.ndarray, rows: np.ndarray) -> tuple[int, ...]:
    table = stability.step_table(structure)
    if table.fourth[rows[0]] < 0:
        return tuple(structure.faces[int(table.base[rows[0]])].nodes)
    margin = stability.resting(structure, positions, rows).margin[0]
    on_fourth = stability.support(structure, positions, rows).on_fourth[0]
    s = int(np.argmax(margin))  # the facet of the edge with the largest resting margin holds the CoM
    other = table.fourth[rows[s]] if on_fourth[s] else table.third[rows[s]]
    return int(table.a[rows[s]]), int(table.b[rows[s]]), int(other)
