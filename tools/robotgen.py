"""Generate robot files for spherical tensegrities (workstation tool).

Writes the shipped robots (`onboard/robots/*.yaml`) from their geometry, so the files can be
regenerated and checked, and makes new ones for other sizes:

    python -m tensegrity_roll.tools.robotgen six-rod --rod-length 0.30 --stiffness 300 --springs 1 \
        --d-min 0.05 --d-max 0.10 --out my-robot.yaml

Node numbering follows the paper (labels 1..N, indices 0..N-1). Outer faces are found as the
convex hull of the start positions, and classified by `classify_face`.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.tools.tool_main import one_line_errors

SIX_ROD_CABLES_1_BASED = [
    (1, 5), (1, 6), (1, 9), (1, 11), (2, 7), (2, 8), (2, 9), (2, 11), (3, 5), (3, 6), (3, 10),
    (3, 12), (4, 7), (4, 8), (4, 10), (4, 12), (5, 9), (5, 10), (6, 11), (6, 12), (7, 9), (7, 10),
    (8, 11), (8, 12),
]  # fmt: skip
TWELVE_ROD_CABLES_1_BASED = [
    (1, 3), (1, 7), (1, 9), (1, 17), (2, 4), (2, 8), (2, 11), (2, 23), (3, 5), (3, 15), (3, 18),
    (4, 6), (4, 13), (4, 24), (5, 7), (5, 16), (5, 20), (6, 8), (6, 14), (6, 22), (7, 10), (7, 19),
    (8, 12), (8, 21), (9, 11), (9, 15), (9, 17), (10, 12), (10, 16), (10, 19), (11, 13), (11, 23),
    (12, 14), (12, 21), (13, 15), (13, 24), (14, 16), (14, 22), (15, 18), (16, 20), (17, 19),
    (17, 23), (18, 20), (18, 24), (19, 21), (20, 22), (21, 23), (22, 24),
]  # fmt: skip


def six_rod_positions(rod_length: float) -> np.ndarray:
    """(12, 3) m: the regular six-rod (Jessen-like icosahedron) in the paper's numbering.

    Rods 1-2 and 3-4 lie along x at z = ±L/4, 5-6 and 7-8 along y at x = ±L/4, 9-10 and 11-12
    along z at y = ±L/4; every cable then has length L·sqrt(3/8).
    """
    half, offset = rod_length / 2, rod_length / 4
    rows = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            centre = np.zeros(3)
            centre[(axis + 2) % 3] = sign * offset
            tip = np.zeros(3)
            tip[axis] = half
            rows += [centre + tip, centre - tip]
    return np.array(rows)


def twelve_rod_positions(rod_length: float) -> np.ndarray:
    """(24, 3) m: rhombicuboctahedron vertices in the paper's numbering, rods along the axes.

    Vertices are permutations of (±1, ±1, ±(1+√2)) scaled so that opposite vertices joined by a
    rod are `rod_length` apart. This is a start shape, not an equilibrium (and its rods cross).
    """
    q = 1.0 + np.sqrt(2.0)
    rows = []
    for y, z in [(1, 1), (1, -1), (-1, -1), (-1, 1)]:  # rods along x: nodes 1..8
        rows += [(q, y, z), (-q, y, z)]
    for x, z in [(1, 1), (-1, 1), (-1, -1), (1, -1)]:  # rods along y: nodes 9..16
        rows += [(x, q, z), (x, -q, z)]
    for x, y in [(1, 1), (1, -1), (-1, -1), (-1, 1)]:  # rods along z: nodes 17..24
        rows += [(x, y, q), (x, y, -q)]
    return np.array(rows) * rod_length / (2 * q)


def hull_faces(points: np.ndarray, tol: float = 1e-7, neighbours: int | None = None) -> list[list[int]]:
    """Faces of the convex hull of `points` (P, 3): node lists, counter-clockwise from outside.

    Every triple of points is tried; with `neighbours`, only triples among each point's that many
    nearest (enough for many evenly spread points, whose faces are small)."""
    scale = float(np.max(np.linalg.norm(points - points.mean(0), axis=1)))
    found: dict[frozenset, list[int]] = {}
    for i, j, k in _triples(points, neighbours):
        normal = np.cross(points[j] - points[i], points[k] - points[i])
        size = np.linalg.norm(normal)
        if size < tol * scale**2:
            continue
        normal /= size
        side = (points - points[i]) @ normal
        if np.all(side <= tol * scale):
            pass
        elif np.all(side >= -tol * scale):
            normal, side = -normal, -side
        else:
            continue
        on_plane = frozenset(np.nonzero(np.abs(side) <= tol * scale)[0].tolist())
        if on_plane not in found:
            found[on_plane] = _ccw(points, sorted(on_plane), normal)
    return list(found.values())


def _triples(points: np.ndarray, neighbours: int | None) -> set[tuple[int, ...]] | itertools.combinations:
    if neighbours is None:
        return itertools.combinations(range(len(points)), 3)
    near = np.argsort(np.linalg.norm(points[:, None] - points[None], axis=2), axis=1)[:, : neighbours + 1]
    return {tuple(sorted(t)) for row in near for t in itertools.combinations(row.tolist(), 3)}


def _ccw(points: np.ndarray, nodes: list[int], normal: np.ndarray) -> list[int]:
    centre = points[nodes].mean(0)
    u = points[nodes[0]] - centre
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    angles = [np.arctan2((points[n] - centre) @ v, (points[n] - centre) @ u) for n in nodes]
    ordered = [n for _, n in sorted(zip(angles, nodes, strict=True))]
    start = ordered.index(min(ordered))
    return ordered[start:] + ordered[:start]


def classify_face(
    nodes: Sequence[int], cables: set[frozenset], rods: np.ndarray, points: np.ndarray
) -> str:
    """Kind of an outer face: closed/open triangles, perpendicular/diagonal rectangles."""
    edges = [frozenset((nodes[i], nodes[(i + 1) % len(nodes)])) for i in range(len(nodes))]
    if len(nodes) == 3:
        return "closed" if all(e in cables for e in edges) else "open"
    if len(nodes) == 4:
        rod_of = {int(n): r for r, pair in enumerate(rods) for n in pair}
        normal = np.cross(points[nodes[1]] - points[nodes[0]], points[nodes[2]] - points[nodes[0]])
        normal /= np.linalg.norm(normal)
        axis = points[rods[rod_of[nodes[0]]][1]] - points[rods[rod_of[nodes[0]]][0]]
        aligned = abs(normal @ axis) / np.linalg.norm(axis) > 0.99
        return "perpendicular" if aligned else "diagonal"
    return f"polygon{len(nodes)}"


def robot_document(
    name: str,
    description: str,
    positions: np.ndarray,
    cables_1_based: Sequence[tuple[int, int]],
    total_mass: float,
    cable_defaults: dict,
    step_types: dict,
    classify: Callable[..., str] = classify_face,
    extra: dict | None = None,
    hull_neighbours: int | None = None,
) -> dict:
    """A robot file as a plain mapping, with faces from the convex hull of `positions`."""
    n = len(positions)
    rods = np.array([(2 * r, 2 * r + 1) for r in range(n // 2)])
    cables = [(a - 1, b - 1) for a, b in cables_1_based]
    cable_set = {frozenset(c) for c in cables}
    faces = []
    for nodes in hull_faces(positions, neighbours=hull_neighbours):
        faces.append({"nodes": nodes, "kind": classify(nodes, cable_set, rods, positions)})
    faces.sort(key=lambda f: (f["kind"], f["nodes"]))
    rod_lengths = np.linalg.norm(positions[rods[:, 1]] - positions[rods[:, 0]], axis=1)
    document = {
        "name": name,
        "description": description,
        "schema": 1,
        "nodes": [
            {"label": str(i + 1), "position": [round(float(x), 12) for x in p],
             "mass": round(total_mass / n, 9)}
            for i, p in enumerate(positions)
        ],
        "rods": [
            {"nodes": [int(a), int(b)], "length": round(float(length), 12)}
            for (a, b), length in zip(rods, rod_lengths, strict=True)
        ],
        "cable_defaults": cable_defaults,
        "cables": [[a, b] for a, b in cables],
        "faces": faces,
        "step_types": step_types,
    }
    document.update(extra or {})
    return document


def mirror_permutation(positions: np.ndarray, axis: int) -> list[int]:
    """Node permutation of the reflection that flips coordinate `axis`."""
    flipped = positions.copy()
    flipped[:, axis] *= -1
    distance = np.linalg.norm(flipped[:, None] - positions[None], axis=2)
    return [int(j) for j in distance.argmin(1)]


def six_rod(
    rod_length: float = 0.65,
    stiffness: float = 1193.0,
    springs: int = 2,
    rest_length: float = 0.038,
    d_min: float = 0.20,
    d_max: float = 0.30,
    d_neutral: float | None = None,
    total_mass: float = 2.7,
    name: str = "six-rod",
) -> dict:
    """The six-rod robot file (paper parameters by default)."""
    return robot_document(
        name,
        "Six-rod spherical tensegrity (Jessen's orthogonal icosahedron); each edge is two elastic "
        "cords in series with a linear actuator. Paper node numbering in the labels.",
        six_rod_positions(rod_length),
        SIX_ROD_CABLES_1_BASED,
        total_mass,
        {"springs": springs, "stiffness": stiffness, "rest_length": rest_length,
         "d_min": d_min, "d_max": d_max, "d_neutral": d_max if d_neutral is None else d_neutral},
        {"CO": {"base": "closed", "landing": "open"},
         "OC": {"base": "open", "landing": "closed"},
         "OO": {"base": "open", "landing": "open"}},
        extra={"rod_diameter": 0.02, "rod_contact": False},
    )  # fmt: skip


def twelve_rod(
    rod_length: float = 0.45,
    stiffness: float = 770.6,
    springs: int = 1,
    rest_length: float = 0.038,
    d_min: float = 0.08,
    d_max: float = 0.16,
    d_neutral: float = 0.12,
    total_mass: float = 1.8,
    name: str = "twelve-rod",
) -> dict:
    """The twelve-rod robot file (paper parameters; 0.12 m neutral, the paper's MGMC start)."""
    positions = twelve_rod_positions(rod_length)
    document = robot_document(
        name,
        "Twelve-rod spherical tensegrity (rhombicuboctahedron-like); each edge is an extension "
        "spring in series with a spooled string. Paper node numbering in the labels.",
        positions,
        TWELVE_ROD_CABLES_1_BASED,
        total_mass,
        {"springs": springs, "stiffness": stiffness, "rest_length": rest_length,
         "d_min": d_min, "d_max": d_max, "d_neutral": d_neutral},
        {"PD": {"base": "perpendicular", "landing": "diagonal"},
         "DP": {"base": "diagonal", "landing": "perpendicular"},
         "TD": {"base": "triangle", "landing": "diagonal"}},  # the way out of a triangle
        extra={"rod_diameter": 0.0127, "rod_contact": False,
               "mirror": mirror_permutation(positions, axis=1)},
    )  # fmt: skip
    for face in document["faces"]:
        if len(face["nodes"]) == 3:
            face["kind"] = "triangle"
    return document


_SPHERE_NEIGHBOURS = 10  # a Fibonacci lattice's hull triangles join points among each other's 10 nearest


def sphere_positions(n_rods: int, radius: float) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """(2R, 3) m node positions and 1-based cables of a generated sphere of `n_rods` rods.

    Nodes lie on a Fibonacci lattice of the sphere (point k at height 1 − (2k+1)/2R); rod r joins
    lattice points r and r + R, so every rod spans half the height and the same turn (a twisted,
    non-intersecting bundle through the inside); cables are the edges of the convex hull that are
    not rods, a triangulated net (about three cables per node) that rods push out from the inside.
    Nodes are renumbered so that rod r joins nodes 2r and 2r + 1.
    """
    count = 2 * n_rods
    k = np.arange(count)
    z = 1.0 - (2 * k + 1) / count
    turn = k * np.pi * (3.0 - np.sqrt(5.0))
    ring = np.sqrt(1.0 - z * z)
    lattice = radius * np.stack([ring * np.cos(turn), ring * np.sin(turn), z], axis=1)
    order = np.stack([np.arange(n_rods), np.arange(n_rods) + n_rods], axis=1).ravel()
    positions = lattice[order]
    rods = {frozenset((2 * r, 2 * r + 1)) for r in range(n_rods)}
    edges = set()
    for face in hull_faces(positions, neighbours=_SPHERE_NEIGHBOURS):
        for a, b in zip(face, face[1:] + face[:1], strict=True):
            edges.add(frozenset((a, b)))
    cables = sorted(tuple(sorted(e)) for e in edges - rods)
    return positions, [(a + 1, b + 1) for a, b in cables]


def sphere(
    n_rods: int,
    radius: float = 0.5,
    stiffness: float = 1000.0,
    rest_length: float = 0.02,
    stretch: float = 0.85,
    total_mass: float | None = None,
    name: str | None = None,
) -> dict:
    """A generated sphere of `n_rods` rods (`sphere_positions`) for studies and benchmarks: one
    spring per cable, the actuator's neutral length `stretch` × the mean cable length minus the
    spring's rest length (every cable taut at the start), its range ±15 % around that."""
    positions, cables = sphere_positions(n_rods, radius)
    lengths = [np.linalg.norm(positions[a - 1] - positions[b - 1]) for a, b in cables]
    neutral = round(float(stretch * np.mean(lengths) - rest_length), 6)
    return robot_document(
        name or f"sphere-{n_rods}",
        f"Generated {n_rods}-rod sphere (Fibonacci lattice nodes, rods across, hull cables); "
        "for studies and benchmarks, not a built robot.",
        positions,
        cables,
        0.1 * n_rods if total_mass is None else total_mass,
        {"springs": 1, "stiffness": stiffness, "rest_length": rest_length,
         "d_min": round(0.85 * neutral, 6), "d_max": round(1.15 * neutral, 6), "d_neutral": neutral},
        {},
        hull_neighbours=_SPHERE_NEIGHBOURS,
    )  # fmt: skip


SHIPPED = {
    "six-rod": six_rod,
    "twelve-rod": twelve_rod,
    "six-rod-bench": lambda: six_rod(
        rod_length=0.30, stiffness=400.0, springs=1, rest_length=0.02, d_min=0.08, d_max=0.12,
        total_mass=0.6, name="six-rod-bench",
    ),
}  # fmt: skip


def write_yaml(document: dict, path: Path) -> None:
    """Write a robot document as YAML, atomically."""
    from tensegrity_roll.onboard.core.atomic import write_text_atomic
    from tensegrity_roll.onboard.core.yaml_text import dump_yaml

    header = f"# Generated by tools/robotgen.py: {document['name']}. Indices are 0-based; SI units.\n"
    write_text_atomic(path, header + dump_yaml(document))


PROG = "python -m tensegrity_roll.tools.robotgen"
MAX_RODS = 500  # sphere: 300 rods take 8 s here, 1000 rods 52 s and 290 MB (the hull search grows fast)


@one_line_errors(PROG)
def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("family", choices=["six-rod", "twelve-rod", "sphere", "shipped"])
    parser.add_argument("--rods", type=int, default=30,
                        help=f"sphere: number of rods (at least 3, at most {MAX_RODS}: 1000 rods take a minute)")
    parser.add_argument("--rod-length", type=float)
    parser.add_argument("--stiffness", type=float)
    parser.add_argument("--springs", type=int)
    parser.add_argument("--rest-length", type=float)
    parser.add_argument("--d-min", type=float)
    parser.add_argument("--d-max", type=float)
    parser.add_argument("--d-neutral", type=float)
    parser.add_argument("--mass", type=float, dest="total_mass")
    parser.add_argument("--name")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    if args.family == "shipped":
        folder = Path(__file__).resolve().parent.parent / "onboard" / "model" / "robots"
        for name, make in SHIPPED.items():
            write_yaml(make(), folder / f"{name}.yaml")
            print(f"wrote {folder / name}.yaml")
        return 0
    options = {k: v for k, v in vars(args).items() if k not in ("family", "out", "rods") and v is not None}
    return _generate(parser, args, options)


def _generate(parser: argparse.ArgumentParser, args: argparse.Namespace, options: dict) -> int:
    """Build, check (as `load_robot` would) and write or print the robot file `args` ask for."""
    from tensegrity_roll.onboard.model.robot_files import robot_from_dict

    for key, value in options.items():
        if not isinstance(value, float):
            continue
        low_ok = value >= 0 if key == "rest_length" else value > 0  # a spring may have no free length
        if not (math.isfinite(value) and low_ok):
            flag = {"total_mass": "mass"}.get(key, key).replace("_", "-")
            kind = "non-negative" if key == "rest_length" else "positive"
            raise TensegrityError(f"--{flag} must be a {kind} number, got {value}")
    if args.out is not None and args.out.is_dir():
        raise TensegrityError(f"--out {str(args.out)!r} is a directory, not a file")
    if args.family == "sphere":
        if not 3 <= args.rods <= MAX_RODS:
            parser.error(f"--rods must be at least 3 and at most {MAX_RODS}, got {args.rods}")
        unknown = sorted(set(options) - {"stiffness", "rest_length", "total_mass", "name"})
        if unknown:
            parser.error(f"sphere takes --stiffness, --rest-length, --mass, --name (not {', '.join(unknown)})")
        document = sphere(args.rods, **options)
    else:
        document = (six_rod if args.family == "six-rod" else twelve_rod)(**options)
    structure = robot_from_dict(document)  # the robot file's own checks (d_min < d_max, ranges, ...)
    if args.out:
        write_yaml(document, args.out)
        print(f"wrote {args.out}: robot {structure.name!r}, {structure.n_nodes} nodes, {structure.n_rods} rods, "
              f"{structure.n_cables} cables")  # fmt: skip
    else:
        from tensegrity_roll.onboard.core.yaml_text import dump_yaml

        sys.stdout.write(dump_yaml(document))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
