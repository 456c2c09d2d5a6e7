"""Policy libraries: YAML files of policies for one robot, looked up through the robot's symmetry.

A library stores one policy per step type (and per failure set, for recomputed ones); `find`
answers for every base polygon and rotation edge: each stored policy is indexed under every image
of its (base, edge, failures) by the symmetry group, so a lookup is one dictionary access.

File format (schema 1)::

    schema_version: 1
    robot: six-rod
    robot_hash: 2164cfe7f7373a48      # onboard.structure.Structure.definition_hash
    policies:
      - {step_type: CO, base: [0, 8, 9], axis: [0, 9], landing: [...], lengths: [...], ...}

Files are written atomically; a malformed file or one made for another robot definition is
rejected with a message naming the problem, and so is an entry (shipped or not) whose `lengths`
or `actuated` lengths lie outside a cable's limits, or whose `actuated` disagrees with `lengths`:
an edited file never commands an actuator outside its limits. `heuristic` is a record; a cached
policy's h is measured again when `recompute` uses it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path

import yaml
from tensegrity_roll.onboard.core.atomic import write_text_atomic
from tensegrity_roll.onboard.core.text_files import read_text
from tensegrity_roll.onboard.core.yaml_text import dump_yaml, load_yaml, yaml_problem
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.policies.policy import Policy, PolicyError, policy_from_dict
from tensegrity_roll.policies.symmetry import face_image, symmetry_group

SCHEMA_VERSION = 1
LIBRARY_DIR = Path(__file__).resolve().parent / "library"

FailureKey = tuple[frozenset[int], frozenset[tuple[int, float]]]
NO_FAILURES: FailureKey = (frozenset(), frozenset())


def failure_key(broken: Iterable[int] = (), jammed: dict[int, float] | None = None) -> FailureKey:
    """Hashable key of a failure set (cable indices; jammed lengths rounded to 1 nm)."""
    return frozenset(int(c) for c in broken), frozenset((int(c), round(v, 9)) for c, v in (jammed or {}).items())


DYNAMIC_SUCCESS = 0.95  # fraction of the dynamic sweep a policy must land in to be preferred


def preference(policy: Policy) -> tuple[int, float, float]:
    """Lookup rank, smaller first: policies measured to land in at least `DYNAMIC_SUCCESS` of the
    dynamic world's sweep (by success, then robust h), then those whose robust h is known and ≤ 0
    (by robust h), then the others by nominal h — robustness beats the most negative nominal h."""
    robust = policy.robust_heuristic
    robust_key = robust if robust is not None else float("inf")
    if policy.dynamic_success is not None and policy.dynamic_success >= DYNAMIC_SUCCESS:
        return 0, -policy.dynamic_success, robust_key
    if robust is not None and robust <= 0:
        return 1, robust, policy.heuristic
    return 2, policy.heuristic, robust_key


class PolicyLibrary:
    """Policies of one robot, indexed by (step type, base, edge, failures) through symmetry."""

    def __init__(self, structure: Structure, policies: Iterable[Policy] = ()) -> None:
        self.structure = structure
        self.robot_hash = structure.definition_hash()
        self.policies: list[Policy] = []
        self._index: dict[tuple, tuple[int, int]] = {}
        for policy in policies:
            self.add(policy)

    def add(self, policy: Policy) -> None:
        """Store a policy (replacing one for the same step and failures that `preference` ranks lower)."""
        if policy.robot_hash != self.robot_hash:
            raise PolicyError(f"policy for {policy.robot} ({policy.robot_hash}) does not fit this robot definition")
        number = len(self.policies)
        self.policies.append(policy)
        group = symmetry_group(self.structure)
        for e, element in enumerate(group):
            broken = element.map_cable_set(policy.broken)
            jammed = frozenset((element.cables[c], round(v, 9)) for c, v in policy.jammed.items())
            key = (policy.step_type, face_image(self.structure, element, policy.base),
                   frozenset(element.map_nodes(policy.axis)), (broken, jammed))  # fmt: skip
            held = self._index.get(key)
            if held is None or preference(self.policies[held[0]]) > preference(policy):
                self._index[key] = (number, e)

    def find(
        self, step_type: str, base: int, axis: tuple[int, int], failures: FailureKey = NO_FAILURES
    ) -> Policy | None:
        """The best stored policy for this step, mapped to this base and edge, or None."""
        held = self._index.get((step_type.upper(), base, frozenset(axis), failures))
        if held is None:
            return None
        policy = self.policies[held[0]]
        element = symmetry_group(self.structure)[held[1]]
        if held[1] == 0:
            return policy
        origin = {"base": list(self.structure.faces[policy.base].nodes), "axis": list(policy.axis)}
        return replace(policy.mapped(self.structure, element), settings={**policy.settings, "mapped_from": origin})

    def for_failures(self, failures: FailureKey) -> list[Policy]:
        """Stored policies that assume exactly these failures."""
        return [p for p in self.policies if p.failures == failures]

    def to_dict(self) -> dict:
        return {
            "schema_version": SCHEMA_VERSION,
            "robot": self.structure.name,
            "robot_hash": self.robot_hash,
            "policies": [p.to_dict(self.structure) for p in self.policies],
        }

    def save(self, path: str | Path) -> None:
        """Write the library atomically (a crash leaves the old file or the new one, whole)."""
        text = dump_yaml(self.to_dict())
        write_text_atomic(path, f"# Policy library for {self.structure.name}; indices 0-based, SI units.\n{text}")


def load_library(path: str | Path, structure: Structure) -> PolicyLibrary:
    """Read and validate a library file for `structure`; PolicyError names the problem."""
    file = Path(path)
    text = read_text(file, "policy library", PolicyError)
    try:
        data = load_yaml(text)
    except yaml.YAMLError as error:
        raise PolicyError(f"policy library {str(file)!r} is not valid YAML: {yaml_problem(error)}") from None
    if not isinstance(data, dict):
        raise PolicyError(f"policy library {str(file)!r}: top level must be a mapping")
    if data.get("schema_version") != SCHEMA_VERSION:
        raise PolicyError(f"policy library {str(file)!r}: schema_version must be {SCHEMA_VERSION}, "
                          f"got {data.get('schema_version')!r}")  # fmt: skip
    if data.get("robot") != structure.name:
        raise PolicyError(f"policy library {str(file)!r} is for robot {data.get('robot')!r}, not {structure.name!r}")
    robot_hash = structure.definition_hash()
    if data.get("robot_hash") != robot_hash:
        raise PolicyError(f"policy library {str(file)!r} was made for another definition of {structure.name} "
                          f"(hash {data.get('robot_hash')}, robot file has {robot_hash}): give the edited robot a "
                          "`name:` of its own (it then starts with no library and recomputes its policies onboard), "
                          "or use a library made for this definition")  # fmt: skip
    entries = data.get("policies")
    if not isinstance(entries, list):
        raise PolicyError(f"policy library {str(file)!r}: 'policies' must be a list")
    policies = [policy_from_dict(structure, robot_hash, entry, f"{file.name}: policies[{k}]")
                for k, entry in enumerate(entries)]  # fmt: skip
    return PolicyLibrary(structure, policies)


def load_libraries(structure: Structure, paths: Iterable[str | Path]) -> PolicyLibrary:
    """The shipped library plus the policies of every file in `paths` (e.g. an atlas), in one index."""
    library = load_shipped_library(structure)
    for path in paths:
        for policy in load_library(path, structure).policies:
            library.add(policy)
    return library


def shipped_library_path(robot: str) -> Path:
    """Where the shipped library of a robot lives."""
    return LIBRARY_DIR / f"{robot}.yaml"


def load_shipped_library(structure: Structure) -> PolicyLibrary:
    """The library shipped for a robot, or an empty one if none ships."""
    path = shipped_library_path(structure.name)
    return load_library(path, structure) if path.is_file() else PolicyLibrary(structure)
