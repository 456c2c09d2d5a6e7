"""PNG plots for the workstation tools (matplotlib is the optional `tools` extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.core.atomic import write_atomic
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import stability


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise TensegrityError("plots need matplotlib: pip install 'tensegrity-roll[tools]'") from None
    return plt


def png_path(path: str | Path) -> Path:
    """`path`, with '.png' added when its name does not end in it (every plot is a PNG)."""
    path = Path(path)
    return path if path.suffix.lower() == ".png" else path.with_name(path.name + ".png")


def _save(plt, figure, path: Path) -> Path:
    """Write a figure as PNG, atomically (folders made as needed), and release it; the path
    written (`png_path`). TensegrityError when it cannot be written."""
    try:
        figure.tight_layout()
        return write_atomic(png_path(path), lambda stream: figure.savefig(stream, format="png", dpi=110))
    finally:
        plt.close(figure)


def plot_mgmc_history(history: list[dict], folder: str | Path, title: str) -> Path:
    """Mean ± std and minimum h per generation (as the paper's Fig. 8a)."""
    plt = _pyplot()
    rows = [h for h in history if h["mean"] is not None]
    generations = [h["generation"] for h in rows]
    figure, axes = plt.subplots(figsize=(6, 4))
    axes.errorbar(generations, [h["mean"] for h in rows], yerr=[h["std"] for h in rows], fmt="o-", ms=3,
                  capsize=2, label="mean ± std")  # fmt: skip
    axes.plot(generations, [h["min"] for h in rows], "s-", ms=3, label="minimum")
    axes.axhline(0.0, color="k", lw=0.8, label="h = 0 (below it the shape tips over its edge)")
    axes.set_xlabel("generation")
    axes.set_ylabel("heuristic h (m)")
    axes.set_title(title)
    axes.legend()
    return _save(plt, figure, Path(folder) / f"{title.replace(' ', '-')}-history.png")


def plot_shape(structure: Structure, positions: np.ndarray, base: int, folder: str | Path, name: str) -> Path:
    """A shape in its base's ground frame, in perspective and from above, with a legend: rods,
    cables, base polygon, centre of mass and GCoM (as the paper's Fig. 9); axes in m."""
    plt = _pyplot()
    face = structure.faces[base].nodes
    row = stability.step_table(structure).find(base, face[0], face[1])
    frame = stability.support(structure, positions[None], np.array([row]))
    down, axis = frame.down[0, 0], frame.axis[0, 0]
    side = np.cross(down, axis)
    x = (positions - frame.origin[0, 0]) @ np.stack([axis, side, -down], axis=1)
    com = stability.centre_of_mass(structure, positions[None])[0]
    com = (com - frame.origin[0, 0]) @ np.stack([axis, side, -down], axis=1)
    figure = plt.figure(figsize=(11, 5.5))
    for k, (elevation, azimuth, label) in enumerate([(20, -60, "perspective"), (90, -90, "from above")]):
        axes = figure.add_subplot(1, 2, k + 1, projection="3d")
        for n, (i, j) in enumerate(structure.rods):
            axes.plot(*x[[i, j]].T, color="k", lw=2.5, label="rod" if n == 0 else None)
        for n, (i, j) in enumerate(structure.cables):
            axes.plot(*x[[i, j]].T, color="tab:gray", lw=0.8, ls="--", label="cable" if n == 0 else None)
        polygon = x[[*face, face[0]]]
        axes.plot(*polygon.T, color="tab:green", lw=2, label="base polygon")
        axes.scatter(*com, color="tab:blue", marker="*", s=80, label="centre of mass")
        axes.scatter(com[0], com[1], 0.0, color="tab:blue", marker="x", s=60, label="GCoM (on the ground)")
        axes.view_init(elevation, azimuth)
        axes.set_title(label)
        axes.set_box_aspect((1, 1, 1))
        axes.set_xlabel(f"along edge {face[0]}-{face[1]} (m)")
        axes.set_ylabel("into the base (m)")
        if elevation < 90:
            axes.set_zlabel("up (m)")
            axes.legend(loc="upper left", fontsize=8)
        else:  # seen from above, the height axis is a line: no ticks to overlap
            axes.set_zticks([])
    figure.suptitle(name.replace("-", " "))
    return _save(plt, figure, Path(folder) / f"{name}.png")


EVENT_STYLE = {"cable_break": ("X", "tab:red", "cable break"), "jam": ("s", "tab:orange", "jammed actuator"),
               "step_failed": ("v", "tab:purple", "failed step")}  # fmt: skip


def plot_path(structure: Structure, path: list[list[float]], faces_world: list[np.ndarray], goal: tuple[float, float],
              file: str | Path, title: str, events: list[dict] = ()) -> Path:  # fmt: skip
    """GCoM positions and the landed polygons on the ground (as the paper's Fig. 7): the start,
    each landing numbered, and the faults seen (`events`: kind, label, at = (x, y) m)."""
    plt = _pyplot()
    figure, axes = plt.subplots(figsize=(8.5, 5))
    for k, polygon in enumerate(faces_world):
        closed = np.vstack([polygon, polygon[:1]])
        axes.fill(closed[:, 0], closed[:, 1], alpha=0.15, color="tab:green", label="landed polygon" if k == 0 else None)
        axes.plot(closed[:, 0], closed[:, 1], color="tab:green", lw=0.8)
    points = np.array(path)
    axes.plot(points[:, 0], points[:, 1], "o-", color="tab:blue", ms=4, label="GCoM")
    axes.plot(*points[0], "D", color="k", ms=8, label="start")
    for k, (x, y) in enumerate(points[1:], start=1):
        axes.annotate(str(k), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    labelled = set()
    for event in events:
        marker, colour, name = EVENT_STYLE.get(event["kind"], ("P", "tab:gray", event["kind"]))
        axes.plot(*event["at"], marker, color=colour, ms=11, label=None if name in labelled else name)
        labelled.add(name)
    axes.plot(*goal, "r*", ms=14, label="goal")
    axes.set_aspect("equal")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_title(title)
    axes.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)  # beside the path, not over the goal
    return _save(plt, figure, Path(file))


def plot_step(structure: Structure, positions: np.ndarray, tensions: np.ndarray, actuated: list[int], row: int,
              file: str | Path, title: str) -> Path:  # fmt: skip
    """A shape in 3D on the ground plane of step-table row `row`: rods, cables coloured by tension
    (N), actuated cables drawn thick, the base polygon, the centre of mass and its ground projection
    (GCoM), and the rotation edge."""
    plt = _pyplot()
    from matplotlib import cm, colors

    table = stability.step_table(structure)
    frame = stability.support(structure, positions[None], np.array([row]))
    down, axis = frame.down[0, 0], frame.axis[0, 0]
    basis = np.stack([axis, np.cross(down, axis), -down], axis=1)
    x = (positions - frame.origin[0, 0]) @ basis
    com = (stability.centre_of_mass(structure, positions[None])[0] - frame.origin[0, 0]) @ basis
    scale = colors.Normalize(vmin=0.0, vmax=max(float(np.max(tensions)), 1e-9))
    figure = plt.figure(figsize=(7, 6))
    axes = figure.add_subplot(projection="3d")
    for i, j in structure.rods:
        axes.plot(*x[[i, j]].T, color="k", lw=3)
    moved = set(actuated)
    for c, (i, j) in enumerate(structure.cables):
        style = {"lw": 3.0, "ls": "-"} if c in moved else {"lw": 1.0, "ls": "-" if tensions[c] > 0 else ":"}
        axes.plot(*x[[i, j]].T, color=cm.viridis(scale(tensions[c])), **style)
    base = structure.faces[int(table.base[row])].nodes
    polygon = x[[*base, base[0]]]
    axes.plot(*polygon.T, color="tab:green", lw=2, label="base polygon")
    edge = x[[int(table.a[row]), int(table.b[row])]]
    axes.plot(*edge.T, color="tab:red", lw=4, label="rotation edge")
    axes.scatter(*com, color="tab:blue", marker="*", s=90, label="centre of mass")
    axes.scatter(com[0], com[1], 0.0, color="tab:blue", marker="x", s=70, label="GCoM")
    axes.plot([com[0], com[0]], [com[1], com[1]], [com[2], 0.0], color="tab:blue", lw=0.8, ls="--")
    if moved:
        middles = np.array([x[list(structure.cables[c])].mean(axis=0) for c in sorted(moved)])
        axes.scatter(*middles.T, facecolors="white", edgecolors="k", marker="o", s=40, depthshade=False,
                     label="actuated cable (thick, ○ at its middle)")  # fmt: skip
    figure.colorbar(cm.ScalarMappable(norm=scale, cmap="viridis"), ax=axes, shrink=0.6, label="cable tension (N)")
    axes.set_box_aspect((1, 1, 1))
    axes.set_xlabel("along the edge (m)")
    axes.set_ylabel("into the base (m)")
    axes.set_zlabel("up (m)")
    axes.set_title(title)
    axes.legend(loc="upper left", fontsize=8)
    return _save(plt, figure, Path(file))
