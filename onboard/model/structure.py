"""The tensegrity structure model: nodes, rigid rods, actuated cables and outer faces.

A `Structure` is immutable and validated on construction. It is built from a plain mapping (the
parsed robot file, see `onboard.robot_files`) so this module needs numpy and the standard library
only. All quantities are SI: metres, newtons per metre, kilograms.

Cable model: an edge is ``n`` identical springs (stiffness ``k`` N/m, rest length ``l0`` m) in
series with a rigid length ``d`` (m) set by the actuator. With edge length ``L`` the stretch of
each spring is ``(L - d) / n - l0`` and the tension is ``k`` times that stretch when positive,
zero otherwise (tension-only).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.validate import finite_number, only_known_fields


class StructureError(TensegrityError):
    """A robot definition is invalid; the message names the offending field."""


@dataclass(frozen=True)
class Face:
    """An outer polygon of the structure: node indices in cyclic order and its kind."""

    nodes: tuple[int, ...]
    kind: str

    def edges(self) -> list[tuple[int, int]]:
        """Consecutive node pairs of the cycle, closing edge included."""
        n = len(self.nodes)
        return [(self.nodes[i], self.nodes[(i + 1) % n]) for i in range(n)]


@dataclass(frozen=True)
class StepType:
    """A kind of step: the robot starts on a face of kind `base` and lands on one of `landing`."""

    name: str
    base: str
    landing: str


@dataclass(frozen=True, eq=False)
class Structure:
    """A validated spherical tensegrity. Arrays are read-only; indices are 0-based.

    Shapes: N nodes, R rods, C cables.
    """

    name: str
    positions: np.ndarray  # (N, 3) m, start shape; rods have exactly their lengths
    masses: np.ndarray  # (N,) kg, physical node masses (centre of mass)
    rods: np.ndarray  # (R, 2) int
    rod_lengths: np.ndarray  # (R,) m
    cables: np.ndarray  # (C, 2) int
    springs_per_cable: np.ndarray  # (C,) int, n
    stiffness: np.ndarray  # (C,) N/m, k of one spring
    rest_length: np.ndarray  # (C,) m, l0 of one spring
    d_min: np.ndarray  # (C,) m
    d_max: np.ndarray  # (C,) m
    d_neutral: np.ndarray  # (C,) m
    faces: tuple[Face, ...]
    step_types: tuple[StepType, ...] = ()
    node_labels: tuple[str, ...] = ()
    rod_diameter: float = 0.0  # m, used only when rod contact is switched on
    rod_contact: bool = False  # default of the rod-contact switch
    mirror: tuple[int, ...] = ()  # optional sagittal mirror as a node permutation
    description: str = ""
    source: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def n_nodes(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_rods(self) -> int:
        return int(self.rods.shape[0])

    @property
    def n_cables(self) -> int:
        return int(self.cables.shape[0])

    @property
    def effective_stiffness(self) -> np.ndarray:
        """(C,) N/m: axial stiffness of the whole edge, k / n."""
        return self.stiffness / self.springs_per_cable

    @property
    def slack_length(self) -> np.ndarray:
        """(C,) m: edge length below which the edge carries no tension, for the neutral d."""
        return self.d_neutral + self.springs_per_cable * self.rest_length

    def cable_index(self, i: int, j: int) -> int:
        """Index of the cable joining nodes i and j (either order); StructureError if none."""
        key = (min(i, j), max(i, j))
        index = self._cable_lookup.get(key)
        if index is None:
            raise StructureError(f"no cable joins nodes {i} and {j} in robot {self.name!r}")
        return index

    @property
    def _cable_lookup(self) -> dict[tuple[int, int], int]:
        lookup = self.__dict__.get("_lookup_cache")
        if lookup is None:
            lookup = {(int(min(a, b)), int(max(a, b))): c for c, (a, b) in enumerate(self.cables)}
            object.__setattr__(self, "_lookup_cache", lookup)
        return lookup

    def step_type(self, name: str) -> StepType:
        """The step type called `name` (case-insensitive); StructureError names the choices."""
        for step in self.step_types:
            if step.name.upper() == name.upper():
                return step
        choices = ", ".join(s.name for s in self.step_types) or "none defined"
        raise StructureError(f"robot {self.name!r} has no step type {name!r} (choices: {choices})")

    def definition_hash(self) -> str:
        """A short hash of everything that determines the mechanics (not labels or text)."""
        payload = {
            "positions": np.round(self.positions, 9).tolist(),
            "masses": self.masses.tolist(),
            "rods": self.rods.tolist(),
            "rod_lengths": self.rod_lengths.tolist(),
            "cables": self.cables.tolist(),
            "n": self.springs_per_cable.tolist(),
            "k": self.stiffness.tolist(),
            "l0": self.rest_length.tolist(),
            "d": [self.d_min.tolist(), self.d_max.tolist(), self.d_neutral.tolist()],
            "faces": [[list(f.nodes), f.kind] for f in self.faces],
        }
        text = json.dumps(payload, sort_keys=True).encode()
        return hashlib.sha256(text).hexdigest()[:16]


CABLE_FIELDS = frozenset({"springs", "stiffness", "rest_length", "d_min", "d_max", "d_neutral"})
FIELDS = {  # the fields each part of a robot file may have; any other is a misspelling
    "robot file": frozenset({"name", "description", "schema", "nodes", "rods", "cable_defaults", "cables", "faces",
                             "step_types", "rod_diameter", "rod_contact", "mirror"}),
    "node": frozenset({"position", "mass", "label"}),
    "rod": frozenset({"nodes", "length"}),
    "cable": CABLE_FIELDS | {"nodes"},
    "cable_defaults": CABLE_FIELDS,
    "face": frozenset({"nodes", "kind"}),
    "step type": frozenset({"base", "landing"}),
}  # fmt: skip


def _require(mapping: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in mapping:
        raise StructureError(f"{where}: missing field {key!r}")
    return mapping[key]


def _float_array(value: Any, where: str, length: int | None = None) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StructureError(f"{where}: expected numbers, got {value!r}") from None
    if length is not None and array.shape != (length,):
        raise StructureError(f"{where}: expected {length} values, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise StructureError(f"{where}: values must be finite")
    return array


def _per_cable(spec: Mapping[str, Any], key: str, defaults: Mapping[str, Any], where: str) -> float:
    if key in spec:
        value = spec[key]
    elif key in defaults:
        value = defaults[key]
    else:
        raise StructureError(f"{where}: missing field {key!r} (and no default in cable_defaults)")
    return finite_number(value, f"{where}.{key}", StructureError)


def _node_pair(value: Any, n_nodes: int, where: str) -> tuple[int, int]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        raise StructureError(f"{where}: expected a pair of node indices, got {value!r}")
    pair = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int):
            raise StructureError(f"{where}: node index {v!r} is not an integer")
        if not 0 <= v < n_nodes:
            raise StructureError(f"{where}: unknown node {v} (robot has nodes 0..{n_nodes - 1})")
        pair.append(v)
    if pair[0] == pair[1]:
        raise StructureError(f"{where}: joins node {pair[0]} to itself")
    return pair[0], pair[1]


def structure_from_dict(data: Mapping[str, Any]) -> Structure:
    """Build and validate a Structure from a parsed robot file (see docs/robot-file.md)."""
    if not isinstance(data, Mapping):
        raise StructureError("robot file: top level must be a mapping")
    only_known_fields(data, FIELDS["robot file"], "robot file", StructureError)
    name = str(_require(data, "name", "robot file"))
    nodes_spec = _require(data, "nodes", "robot file")
    if not isinstance(nodes_spec, Sequence) or len(nodes_spec) < 2:
        raise StructureError("nodes: expected a list of at least two nodes")
    positions, masses, labels = [], [], []
    for i, node in enumerate(nodes_spec):
        where = f"nodes[{i}]"
        if not isinstance(node, Mapping):
            raise StructureError(f"{where}: expected a mapping with 'position'")
        only_known_fields(node, FIELDS["node"], where, StructureError)
        positions.append(_float_array(_require(node, "position", where), f"{where}.position", 3))
        masses.append(float(_float_array(node.get("mass", 0.0), f"{where}.mass")))
        labels.append(str(node.get("label", i)))
    positions_array = np.array(positions)
    masses_array = np.array(masses)
    if np.any(masses_array < 0):
        raise StructureError("nodes: mass must not be negative")
    if masses_array.sum() <= 0:
        masses_array = np.ones(len(positions))
    n_nodes = len(positions)

    rods, rod_lengths = _parse_rods(_require(data, "rods", "robot file"), positions_array)
    cable_columns = _parse_cables(data, n_nodes, rods)
    faces = _parse_faces(data.get("faces", []), positions_array, rods, cable_columns["cables"])
    step_types = _parse_step_types(data.get("step_types", {}), faces)
    mirror = _parse_mirror(data.get("mirror"), n_nodes)
    rod_contact = data.get("rod_contact", False)
    if not isinstance(rod_contact, bool):
        raise StructureError(f"rod_contact: expected true or false, got {rod_contact!r}")
    diameter = float(_float_array(data.get("rod_diameter", 0.0), "rod_diameter"))
    if diameter < 0:
        raise StructureError("rod_diameter: must not be negative")
    structure = Structure(
        name=name,
        positions=positions_array,
        masses=masses_array,
        rods=rods,
        rod_lengths=rod_lengths,
        faces=faces,
        step_types=step_types,
        node_labels=tuple(labels),
        rod_diameter=diameter,
        rod_contact=rod_contact,
        mirror=mirror,
        description=str(data.get("description", "")),
        source=dict(data),
        **cable_columns,
    )
    for array in vars(structure).values():
        if isinstance(array, np.ndarray):
            array.setflags(write=False)
    return structure


def _parse_rods(spec: Any, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(spec, Sequence) or not spec:
        raise StructureError("rods: expected a non-empty list")
    pairs, lengths, owner = [], [], {}
    for r, rod in enumerate(spec):
        where = f"rods[{r}]"
        if isinstance(rod, Mapping):
            only_known_fields(rod, FIELDS["rod"], where, StructureError)
            pair = _node_pair(_require(rod, "nodes", where), len(positions), f"{where}.nodes")
            given = rod.get("length")
        else:
            pair, given = _node_pair(rod, len(positions), where), None
        for node in pair:
            if node in owner:
                raise StructureError(
                    f"{where}: node {node} already belongs to rod {owner[node]}; "
                    "every node may end at most one rod"
                )
            owner[node] = r
        measured = float(np.linalg.norm(positions[pair[1]] - positions[pair[0]]))
        if measured <= 0:
            raise StructureError(f"{where}: its two nodes coincide")
        if given is not None:
            length = float(_float_array(given, f"{where}.length"))
            if length <= 0:
                raise StructureError(f"{where}.length: must be positive")
            if abs(measured - length) > 1e-6 * length:
                raise StructureError(
                    f"{where}: node positions are {measured:.6f} m apart, length says {length:.6f} m"
                )
        pairs.append(pair)
        lengths.append(measured)
    return np.array(pairs, dtype=np.intp), np.array(lengths)


def _parse_cables(data: Mapping[str, Any], n_nodes: int, rods: np.ndarray) -> dict[str, np.ndarray]:
    spec = _require(data, "cables", "robot file")
    defaults = data.get("cable_defaults", {}) or {}
    if not isinstance(defaults, Mapping):
        raise StructureError("cable_defaults: expected a mapping")
    only_known_fields(defaults, FIELDS["cable_defaults"], "cable_defaults", StructureError)
    if not isinstance(spec, Sequence) or not spec:
        raise StructureError("cables: expected a non-empty list")
    rod_pairs = {tuple(sorted(map(int, r))) for r in rods}
    seen: dict[tuple[int, int], int] = {}
    columns: dict[str, list] = {k: [] for k in ("cables", "n", "k", "l0", "d_min", "d_max", "d_neutral")}
    for c, cable in enumerate(spec):
        where = f"cables[{c}]"
        entry = cable if isinstance(cable, Mapping) else {"nodes": cable}
        only_known_fields(entry, FIELDS["cable"], where, StructureError)
        pair = _node_pair(_require(entry, "nodes", where), n_nodes, f"{where}.nodes")
        key = tuple(sorted(pair))
        if key in seen:
            raise StructureError(f"{where}: duplicate cable {list(key)} (also cables[{seen[key]}])")
        if key in rod_pairs:
            raise StructureError(f"{where}: nodes {list(key)} are joined by a rod already")
        seen[key] = c
        n = _per_cable(entry, "springs", defaults, where)
        if n < 1 or n != int(n):
            raise StructureError(f"{where}.springs: must be a whole number ≥ 1, got {n}")
        k = _per_cable(entry, "stiffness", defaults, where)
        if k <= 0:
            raise StructureError(f"{where}.stiffness: must be positive, got {k}")
        l0 = _per_cable(entry, "rest_length", defaults, where)
        if l0 < 0:
            raise StructureError(f"{where}.rest_length: must not be negative, got {l0}")
        d_min = _per_cable(entry, "d_min", defaults, where)
        d_max = _per_cable(entry, "d_max", defaults, where)
        if d_min < 0:
            raise StructureError(f"{where}.d_min: must not be negative, got {d_min}")
        if d_min > d_max:
            raise StructureError(f"{where}: d_min {d_min} m is greater than d_max {d_max} m")
        d_neutral = _per_cable(entry, "d_neutral", defaults, where)
        if not d_min <= d_neutral <= d_max:
            raise StructureError(f"{where}.d_neutral: {d_neutral} m is outside [{d_min}, {d_max}] m")
        for name, value in zip(
            columns, (pair, int(n), k, l0, d_min, d_max, d_neutral), strict=True
        ):
            columns[name].append(value)
    return {
        "cables": np.array(columns["cables"], dtype=np.intp),
        "springs_per_cable": np.array(columns["n"], dtype=float),
        "stiffness": np.array(columns["k"]),
        "rest_length": np.array(columns["l0"]),
        "d_min": np.array(columns["d_min"]),
        "d_max": np.array(columns["d_max"]),
        "d_neutral": np.array(columns["d_neutral"]),
    }


def _spans_parallel_rods(a: int, b: int, rod_of: dict[int, int], rods: np.ndarray, x: np.ndarray) -> bool:
    """True when a and b end two parallel rods and the segment a-b is square to them (an open
    triangle's missing edge)."""
    if a not in rod_of or b not in rod_of or rod_of[a] == rod_of[b]:
        return False
    first, second = (x[rods[rod_of[n]][1]] - x[rods[rod_of[n]][0]] for n in (a, b))
    first, second = first / np.linalg.norm(first), second / np.linalg.norm(second)
    span = x[b] - x[a]
    span = span / np.linalg.norm(span)
    return abs(first @ second) > 0.99 and abs(span @ first) < 0.1


def _parse_faces(
    spec: Any, positions: np.ndarray, rods: np.ndarray, cables: np.ndarray
) -> tuple[Face, ...]:
    if not isinstance(spec, Sequence):
        raise StructureError("faces: expected a list")
    n_nodes = len(positions)
    members = {tuple(sorted(map(int, p))) for p in rods} | {tuple(sorted(map(int, p))) for p in cables}
    rod_of = {int(n): r for r, pair in enumerate(rods) for n in pair}
    faces = []
    for f, face in enumerate(spec):
        where = f"faces[{f}]"
        if not isinstance(face, Mapping):
            raise StructureError(f"{where}: expected a mapping with 'nodes' and 'kind'")
        only_known_fields(face, FIELDS["face"], where, StructureError)
        nodes = _require(face, "nodes", where)
        kind = str(_require(face, "kind", where))
        if not isinstance(nodes, Sequence) or len(nodes) < 3:
            raise StructureError(f"{where}.nodes: a face needs at least three nodes")
        for v in nodes:
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n_nodes:
                raise StructureError(f"{where}.nodes: unknown node {v!r}")
        if len(set(nodes)) != len(nodes):
            raise StructureError(f"{where}.nodes: repeats a node")
        result = Face(tuple(int(v) for v in nodes), kind)
        for a, b in result.edges():
            key = (min(a, b), max(a, b))
            if key not in members and not _spans_parallel_rods(a, b, rod_of, rods, positions):
                raise StructureError(
                    f"{where}: edge {list(key)} is neither a member nor the span between the ends of "
                    "two parallel rods; the face is not a cycle of the structure"
                )
        faces.append(result)
    return tuple(faces)


def _parse_step_types(spec: Any, faces: tuple[Face, ...]) -> tuple[StepType, ...]:
    if not isinstance(spec, Mapping):
        raise StructureError("step_types: expected a mapping NAME: {base: KIND, landing: KIND}")
    kinds = {f.kind for f in faces}
    steps = []
    for name, entry in spec.items():
        where = f"step_types.{name}"
        if not isinstance(entry, Mapping):
            raise StructureError(f"{where}: expected a mapping with 'base' and 'landing'")
        only_known_fields(entry, FIELDS["step type"], where, StructureError)
        base, landing = str(_require(entry, "base", where)), str(_require(entry, "landing", where))
        for role, kind in (("base", base), ("landing", landing)):
            if kind not in kinds:
                raise StructureError(f"{where}.{role}: no face has kind {kind!r}")
        steps.append(StepType(str(name), base, landing))
    return tuple(steps)


def _parse_mirror(spec: Any, n_nodes: int) -> tuple[int, ...]:
    if spec is None:
        return ()
    if not isinstance(spec, Sequence) or sorted(spec) != list(range(n_nodes)):
        raise StructureError(f"mirror: expected a permutation of the {n_nodes} node indices")
    return tuple(int(v) for v in spec)
