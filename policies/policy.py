"""An actuation policy: the cable lengths that make one step, with what it was computed for.

Plain data with a dict form for YAML/JSON (`to_dict` / `policy_from_dict`, validated). Nodes and
cables are 0-based; lengths in m, h in m, energy in J (potential energy above the neutral's).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.validate import finite_number
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics.stability import face_index
from tensegrity_roll.policies.symmetry import Symmetry, face_image


class PolicyError(TensegrityError):
    """A policy or library file is malformed or does not fit the robot."""


RELEASES = ("tip", "commit", "strike", "settle")  # when the controller returns a step to the neutral, earliest first


@dataclass(frozen=True)
class Policy:
    """One step's actuation. `broken` and `jammed` are the failures it assumes."""

    robot: str
    robot_hash: str
    step_type: str
    base: int  # face index
    axis: tuple[int, int]  # rotation edge (node indices)
    landing: int  # face index, -1 if unknown
    lengths: tuple[float, ...]  # one per cable, m
    heuristic: float  # m
    energy: float  # J
    method: str  # greedy | mgmc | recompute | symmetry
    settings: Mapping[str, Any] = field(default_factory=dict)
    evaluations: int = 0
    seconds: float = 0.0
    broken: frozenset[int] = frozenset()  # cable indices
    jammed: Mapping[int, float] = field(default_factory=dict)  # cable -> m
    status: str = "feasible"
    robust_heuristic: float | None = None  # m: the worst h over perturbed models, when evaluated
    # fraction of the dynamic world's sweep in which the step lands on its planned face and stays,
    # when measured (tools/build_libraries.py --dynamic; tools/robustness.py)
    dynamic_success: float | None = None
    # when the controller returns this step's cables to the neutral (one of `RELEASES`), when the
    # policy was measured to land with its own moment; None: the controller's (`ControllerConfig.release`)
    release: str | None = None

    @classmethod
    def create(cls, structure: Structure, **fields: Any) -> Policy:
        """A policy for `structure` (robot name and definition hash filled in)."""
        fields["lengths"] = tuple(float(v) for v in fields["lengths"])
        fields["broken"] = frozenset(int(c) for c in fields.get("broken", ()))
        fields["jammed"] = {int(c): float(v) for c, v in (fields.get("jammed") or {}).items()}
        return cls(robot=structure.name, robot_hash=structure.definition_hash(), **fields)

    @property
    def failures(self) -> tuple[frozenset[int], frozenset[tuple[int, float]]]:
        """Hashable key of the failures this policy assumes."""
        return self.broken, frozenset((c, round(v, 9)) for c, v in self.jammed.items())

    def actuated(self, structure: Structure) -> list[int]:
        """Cables this policy moves away from the neutral."""
        lengths = np.array(self.lengths)
        frozen = set(self.broken) | set(self.jammed)
        moved = np.nonzero(np.abs(lengths - structure.d_neutral) > 1e-9)[0]
        return [int(c) for c in moved if c not in frozen]

    def mapped(self, structure: Structure, element: Symmetry) -> Policy:
        """This policy carried by a symmetry to the equivalent base, edge and cables."""
        return replace(
            self,
            base=face_image(structure, element, self.base),
            axis=(element.nodes[self.axis[0]], element.nodes[self.axis[1]]),
            landing=face_image(structure, element, self.landing) if self.landing >= 0 else -1,
            lengths=tuple(float(v) for v in element.map_lengths(np.array(self.lengths))),
            broken=element.map_cable_set(self.broken),
            jammed={element.cables[c]: v for c, v in self.jammed.items()},
        )

    def to_dict(self, structure: Structure) -> dict[str, Any]:
        """Readable mapping: faces as node lists, cables named 'I-J'."""
        name = _cable_namer(structure)
        return {
            "step_type": self.step_type,
            "base": list(structure.faces[self.base].nodes),
            "axis": list(self.axis),
            "landing": list(structure.faces[self.landing].nodes) if self.landing >= 0 else None,
            "heuristic": round(self.heuristic, 9),
            **({} if self.robust_heuristic is None else {"robust_heuristic": _rounded(self.robust_heuristic)}),
            **({} if self.dynamic_success is None else {"dynamic_success": round(self.dynamic_success, 4)}),
            **({} if self.release is None else {"release": self.release}),
            "energy": round(self.energy, 9),
            "method": self.method,
            "settings": dict(self.settings),
            "evaluations": int(self.evaluations),
            "seconds": round(self.seconds, 6),
            "status": self.status,
            "broken": sorted(name(c) for c in self.broken),
            "jammed": {name(c): round(v, 9) for c, v in sorted(self.jammed.items())},
            "actuated": {name(c): round(self.lengths[c], 9) for c in self.actuated(structure)},
            "lengths": [round(v, 9) for v in self.lengths],
        }


def _rounded(value: float) -> float | str:
    """A robust h for YAML/JSON: rounded, or the text "inf" (no equilibrium in some model)."""
    return round(value, 9) if np.isfinite(value) else "inf"


def _cable_namer(structure: Structure) -> Callable[[int], str]:
    return lambda c: f"{structure.cables[c][0]}-{structure.cables[c][1]}"


def _cable_by_name(structure: Structure, text: Any, where: str) -> int:
    parts = str(text).split("-")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise PolicyError(f"{where}: {text!r} is not a cable name I-J")
    try:
        return structure.cable_index(int(parts[0]), int(parts[1]))
    except TensegrityError as error:
        raise PolicyError(f"{where}: {error}") from None


def _face_by_nodes(structure: Structure, nodes: Any, where: str) -> int:
    if not isinstance(nodes, list):
        raise PolicyError(f"{where}: expected a list of node indices")
    try:
        return face_index(structure, nodes)
    except TensegrityError as error:
        raise PolicyError(f"{where}: {error}") from None


def _number(value: Any, where: str) -> float:
    return finite_number(value, where, PolicyError)


def _limits(structure: Structure, cable: int) -> str:
    return f"[{structure.d_min[cable]}, {structure.d_max[cable]}] m"


def _check_actuated(structure: Structure, spec: Any, lengths: np.ndarray, where: str) -> None:
    """An entry's `actuated` mapping ('I-J': m, what the actuators are commanded), when given: every
    length within its cable's limits and equal to the one in `lengths` (m, one per cable), else
    PolicyError — an edited file never commands an actuator outside its limits."""
    if spec is None:
        return
    if not isinstance(spec, Mapping):
        raise PolicyError(f"{where}: expected a mapping 'I-J': metres")
    for name, value in spec.items():
        cable = _cable_by_name(structure, name, where)
        metres = _number(value, f"{where}.{name}")
        if not structure.d_min[cable] - 1e-9 <= metres <= structure.d_max[cable] + 1e-9:
            raise PolicyError(f"{where}.{name}: {metres} m is outside {_limits(structure, cable)}")
        if abs(metres - lengths[cable]) > 1e-9:
            raise PolicyError(f"{where}.{name}: {metres} m disagrees with lengths[{cable}] = {lengths[cable]} m")


def policy_from_dict(structure: Structure, robot_hash: str, data: Any, where: str) -> Policy:
    """Validate one library entry against the robot; PolicyError names the field."""
    if not isinstance(data, Mapping):
        raise PolicyError(f"{where}: expected a mapping")
    for key in ("step_type", "base", "axis", "lengths", "heuristic", "method"):
        if key not in data:
            raise PolicyError(f"{where}: missing field {key!r}")
    try:
        structure.step_type(str(data["step_type"]))
    except TensegrityError as error:
        raise PolicyError(f"{where}.step_type: {error}") from None
    base = _face_by_nodes(structure, data["base"], f"{where}.base")
    axis = data["axis"]
    if not isinstance(axis, list) or len(axis) != 2 or not set(axis) <= set(structure.faces[base].nodes):
        raise PolicyError(f"{where}.axis: {axis!r} is not an edge of the base polygon")
    landing = -1 if data.get("landing") is None else _face_by_nodes(structure, data["landing"], f"{where}.landing")
    lengths = data["lengths"]
    if not isinstance(lengths, list) or len(lengths) != structure.n_cables:
        raise PolicyError(f"{where}.lengths: expected {structure.n_cables} lengths")
    values = np.array([_number(v, f"{where}.lengths[{i}]") for i, v in enumerate(lengths)])
    outside = np.nonzero((values < structure.d_min - 1e-9) | (values > structure.d_max + 1e-9))[0]
    if outside.size:
        c = int(outside[0])
        raise PolicyError(f"{where}.lengths[{c}]: {values[c]} m is outside {_limits(structure, c)}")
    _check_actuated(structure, data.get("actuated"), values, f"{where}.actuated")
    broken = frozenset(_cable_by_name(structure, n, f"{where}.broken") for n in data.get("broken", []) or [])
    jammed_spec = data.get("jammed", {}) or {}
    if not isinstance(jammed_spec, Mapping):
        raise PolicyError(f"{where}.jammed: expected a mapping 'I-J': metres")
    jammed = {_cable_by_name(structure, k, f"{where}.jammed"): _number(v, f"{where}.jammed.{k}")
              for k, v in jammed_spec.items()}  # fmt: skip
    settings = data.get("settings", {}) or {}
    if not isinstance(settings, Mapping):
        raise PolicyError(f"{where}.settings: expected a mapping")
    return Policy(
        robot=structure.name,
        robot_hash=robot_hash,
        step_type=str(data["step_type"]).upper(),
        base=base,
        axis=(int(axis[0]), int(axis[1])),
        landing=landing,
        lengths=tuple(float(v) for v in values),
        heuristic=_number(data["heuristic"], f"{where}.heuristic"),
        energy=_number(data.get("energy", 0.0), f"{where}.energy"),
        method=str(data["method"]),
        settings=dict(settings),
        evaluations=int(_number(data.get("evaluations", 0), f"{where}.evaluations")),
        seconds=_number(data.get("seconds", 0.0), f"{where}.seconds"),
        broken=broken,
        jammed=jammed,
        status=str(data.get("status", "feasible")),
        robust_heuristic=_robust_field(data.get("robust_heuristic"), f"{where}.robust_heuristic"),
        dynamic_success=_rate_field(data.get("dynamic_success"), f"{where}.dynamic_success"),
        release=_release_field(data.get("release"), f"{where}.release"),
    )


def _release_field(value: Any, where: str) -> str | None:
    if value is None:
        return None
    if value not in RELEASES:
        raise PolicyError(f"{where}: {value!r} is not a release moment ({', '.join(RELEASES)})")
    return str(value)


def _rate_field(value: Any, where: str) -> float | None:
    if value is None:
        return None
    rate = _number(value, where)
    if not 0.0 <= rate <= 1.0:
        raise PolicyError(f"{where}: {rate} is not a fraction in [0, 1]")
    return rate


def _robust_field(value: Any, where: str) -> float | None:
    if value is None:
        return None
    if value == "inf":
        return float("inf")
    return _number(value, where)
