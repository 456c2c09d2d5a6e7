"""`tensegrity tradeoff NAME [--out DIR] [--json]`: what speed costs in accuracy, measured.

Relaxation rows: a batch of deformed actuations relaxed under each setting (tolerance, mass
factor, float32/float64, warm start, Newton polish); time per shape, mean iterations, the largest
cable-length error (m) and heuristic error (m) against a tight reference (1e-11 N, float64,
polished). Search rows: greedy binary vs three levels, MGMC over generations × samples; time,
evaluations, the policy's h and elastic energy (in the cables, over the neutral shape's), and
whether it verifies (tips over its edge and lands on the intended kind). With `--gravity`, the
modelling option gravity and the ground (`onboard.physics.ground`): relaxation rows of the shapes
resting on the base of their reference step under their weight, against a gravity reference
(1e-11 N), and the row of the paper's model (no gravity) against that reference — the modelling
error gravity removes; a greedy row judged on the ground, verified with gravity.
Writes `tradeoff-NAME.md`, `tradeoff-NAME.json` and a PNG of the Pareto fronts,
and recommends onboard and workstation settings from the data.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

# numpy is imported where it is used, so that `tensegrity tradeoff --help` stays light


def _reference(structure, step: str) -> tuple:
    """(24 deformed actuations (24, C), the neutral shape, their 1e-11 N reference equilibria, the
    reference's best effective h (24,) and its step rows (24,))."""
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax
    from tensegrity_roll.tools.benchmark import _deformed

    lengths = _deformed(structure, 24, seed=3)
    neutral = relax(structure).positions[0]
    reference = relax(structure, lengths, start=neutral, settings=RelaxSettings(tol=1e-11))
    h_best, rows_ref = stability.best_step(structure, reference.positions, stability.step_choice(structure, step))
    return lengths, neutral, reference, h_best, rows_ref


def _relax_rows(structure, step: str, repeat: int) -> list[dict]:
    import numpy as np
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax

    lengths, neutral, reference, h_best, rows_ref = _reference(structure, step)
    # h of the reference's chosen step for every setting: continuous in the shape (the best-step
    # choice itself can jump between near-equal steps)
    picked = np.arange(len(lengths))
    h_ref = stability.heuristic(structure, reference.positions, rows_ref)[picked, picked]
    variants = [(f"tol {tol:g} N", RelaxSettings(tol=tol), True) for tol in (1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-9)]
    variants += [
        ("tol 1e-6, mass factor 0.55", RelaxSettings(mass_factor=0.55), True),
        ("tol 1e-6, mass factor 1.5", RelaxSettings(mass_factor=1.5), True),
        ("tol 1e-6, no Newton polish", RelaxSettings(polish=False), True),
        ("tol 1e-4, no Newton polish", RelaxSettings(tol=1e-4, polish=False), True),
        ("tol 1e-6, cold start", RelaxSettings(), False),
        ("float32, tol 1e-3", RelaxSettings(dtype="float32", tol=1e-3, polish=False), True),
        ("float32, tol 1e-4", RelaxSettings(dtype="float32", tol=1e-4, polish=False), True),
        ("tol 1e-6, no rigidity check", RelaxSettings(check_rigidity=False), True),
    ]
    rows = []
    for name, settings, warm in variants:
        start = neutral if warm else None
        times = []
        for _ in range(repeat):
            began = time.perf_counter()
            result = relax(structure, lengths, start=start, settings=settings)
            times.append(time.perf_counter() - began)
        h = stability.heuristic(structure, result.positions, rows_ref)[picked, picked]
        finite = np.isfinite(h) & np.isfinite(h_best)
        rows.append({
            "kind": "relax", "setting": name, "seconds": float(np.median(times)) / len(lengths),
            "iterations": float(result.iterations.mean()),
            "length_error": float(np.abs(result.cable_lengths - reference.cable_lengths).max()),
            "h_error": float(np.abs(h[finite] - h_ref[finite]).max()) if finite.any() else None,
            "converged": float(result.converged.mean()),
        })  # fmt: skip
    return rows


def _gravity_rows(structure, step: str, repeat: int) -> list[dict]:
    """Relaxation plus `ground.settle` on each shape's reference base, against a gravity reference."""
    import numpy as np
    from tensegrity_roll.onboard.physics import ground, stability
    from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax

    lengths, neutral, tight, _, rows_ref = _reference(structure, step)
    bases = stability.step_table(structure).base[rows_ref]
    reference = ground.settle(structure, tight, bases, tol=1e-10).equilibrium
    picked = np.arange(len(lengths))
    usable = reference.converged

    def errors(shapes) -> tuple[float, float | None]:
        h = stability.heuristic(structure, shapes.positions, rows_ref)[picked, picked]
        h_ref = stability.heuristic(structure, reference.positions, rows_ref)[picked, picked]
        ok = usable & np.isfinite(h)
        length = float(np.abs(shapes.cable_lengths - reference.cable_lengths)[usable].max())
        return length, float(np.abs(h - h_ref)[ok].max()) if ok.any() else None

    length, h_error = errors(tight)
    rows = [{"kind": "relax", "setting": "no gravity (the paper's model) vs the gravity reference", "seconds": 0.0,
             "iterations": 0.0, "length_error": length, "h_error": h_error, "converged": 1.0,
             "model": "gravity"}]  # fmt: skip
    for tol in (1e-4, 1e-6):
        times = []
        for _ in range(repeat):
            began = time.perf_counter()
            free = relax(structure, lengths, start=neutral, settings=RelaxSettings(tol=tol, check_rigidity=False))
            shapes = ground.settle(structure, free, bases, tol=tol).equilibrium
            times.append(time.perf_counter() - began)
        length, h_error = errors(shapes)
        rows.append({"kind": "relax", "setting": f"gravity, tol {tol:g} N (relax + ground.settle)",
                     "seconds": float(np.median(times)) / len(lengths),
                     "iterations": float((shapes.iterations - free.iterations).mean()),
                     "length_error": length, "h_error": h_error,
                     "converged": float((shapes.converged | ~usable).mean()), "model": "gravity"})  # fmt: skip
    return rows


def _search_rows(structure, step: str, workers: int, gravity: bool = False) -> list[dict]:
    from concurrent.futures import ProcessPoolExecutor

    import numpy as np
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
    from tensegrity_roll.policies.policy import Policy
    from tensegrity_roll.policies.verify import verify_policy
    from tensegrity_roll.tools.mgmc import MgmcSettings, mgmc

    choice = stability.step_choice(structure, step)
    symmetric = bool(structure.mirror)
    rows = []

    def record(name: str, result, seconds: float, evaluations: int, method: str, on_ground=None) -> None:
        policy = Policy.create(structure, step_type=step, base=result.base, axis=result.edge, landing=result.landing,
                               lengths=result.lengths, heuristic=result.heuristic, energy=result.energy,
                               method=method)  # fmt: skip
        verified = verify_policy(structure, policy, gravity=on_ground).ok
        rows.append({"kind": "search", "setting": name, "seconds": seconds, "iterations": evaluations,
                     "h": result.heuristic, "energy": result.energy,
                     "lands_as_intended": bool(np.isfinite(result.heuristic) and verified)})  # fmt: skip

    for levels in (2, 3):
        settings = GreedySettings(levels=levels, symmetric=symmetric)
        began = time.perf_counter()
        result = greedy_search(structure, choice, settings, mirror=structure.mirror or None)
        record(f"greedy, {levels} levels{' (mirror pairs)' if symmetric else ''}", result,
               time.perf_counter() - began, result.evaluations, "greedy")  # fmt: skip
    if gravity:
        from tensegrity_roll.onboard.physics.ground import Gravity

        began = time.perf_counter()
        result = greedy_search(structure, choice, GreedySettings(symmetric=symmetric, gravity=Gravity()),
                               mirror=structure.mirror or None)  # fmt: skip
        record(f"greedy, 2 levels{' (mirror pairs)' if symmetric else ''}, gravity (h and check on the ground)",
               result, time.perf_counter() - began, result.evaluations, "greedy", Gravity())  # fmt: skip
    with ProcessPoolExecutor(workers) as pool:
        for generations, samples in ((5, 100), (10, 200), (25, 100), (30, 500)):
            settings = MgmcSettings(generations=generations, samples=samples, delta=0.01, seed=0)
            result = mgmc(structure, choice, settings, executor=pool, workers=workers, progress=None)
            record(f"MGMC {generations} × {samples}", result, result.seconds, result.evaluations, "mgmc")
    return rows


LENGTH_ACCURACY = 1e-5  # m: an onboard relaxation's cable lengths within the actuators' resolution
H_ACCURACY = 1e-4  # m: and its heuristic h within this


def recommend(rows: list[dict]) -> dict:
    """Onboard: the fastest relaxation within `LENGTH_ACCURACY` of cable length (the actuators'
    resolution) and `H_ACCURACY` of h; workstation: the most accurate within twice the onboard cost. Among the paper's
    model's rows (the gravity rows compare with another reference)."""
    relax = [r for r in rows if r["kind"] == "relax" and r["converged"] == 1.0 and "model" not in r]
    good = [r for r in relax if r["length_error"] <= LENGTH_ACCURACY and (r["h_error"] or 0) <= H_ACCURACY]
    onboard = min(good, key=lambda r: r["seconds"]) if good else None
    workstation = None
    if onboard:
        affordable = [r for r in relax if r["seconds"] <= 2 * onboard["seconds"]]
        workstation = min(affordable, key=lambda r: (r["length_error"], r["seconds"]))
    search = [r for r in rows if r["kind"] == "search" and r["lands_as_intended"]]
    fast = min(search, key=lambda r: r["seconds"]) if search else None
    best = min(search, key=lambda r: r["h"]) if search else None
    def name(row: dict | None) -> str | None:
        return row["setting"] if row else None

    return {"onboard_relax": name(onboard), "workstation_relax": name(workstation),
            "onboard_search": name(fast), "workstation_search": name(best)}  # fmt: skip


def markdown(name: str, rows: list[dict], advice: dict, machine: str) -> str:
    lines = [f"# Speed–accuracy trade: {name}", "", f"Machine: {machine}.", "",
             "| setting | s per shape / s | iterations or evaluations | length error (m) | h error (m) | h (m) "
             "| elastic energy over the neutral (J) | verifies |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip

    def cell(row: dict, key: str, fmt: str) -> str:
        value = row.get(key)
        return "" if value is None else format(value, fmt)

    for r in rows:
        verifies = "" if "lands_as_intended" not in r else ("yes" if r["lands_as_intended"] else "no")
        lines.append(f"| {r['setting']} | {r['seconds']:.3g} | {r['iterations']:.4g} | "
                     f"{cell(r, 'length_error', '.2e')} | {cell(r, 'h_error', '.2e')} | {cell(r, 'h', '+.4f')} | "
                     f"{cell(r, 'energy', '.3f')} | {verifies} |")
    lines += ["", "Recommended (from these rows):", ""]
    lines += [f"- {key.replace('_', ' ')}: {value if value is not None else _none_recommended(key, rows)}"
              for key, value in advice.items()]  # fmt: skip
    return "\n".join(lines) + "\n"


def _none_recommended(key: str, rows: list[dict]) -> str:
    """Why `recommend` names no setting for `key` (its JSON says null), in the reader's terms."""
    if key.endswith("_search"):
        searched = any(r["kind"] == "search" for r in rows)
        return "no search found a policy that verifies" if searched else "not searched (--no-search)"
    return (f"no relaxation setting of the paper's model converged on every shape within {LENGTH_ACCURACY * 1e6:g} µm "
            f"of cable length and {H_ACCURACY * 1e3:g} mm of h")


MARKERS = "osD^v<>pPXh*"  # with the ten default colours: a distinct symbol for each of up to 60 rows


def plot(rows: list[dict], path: Path, title: str) -> Path:
    """The relaxation rows (time per shape against cable-length error) and the search rows (time
    against the policy's h), each row a symbol named in its panel's legend; a search row whose
    policy does not verify is drawn hollow and says so."""
    from tensegrity_roll.tools.plots import _pyplot, _save

    plt = _pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 7))
    relax = [r for r in rows if r["kind"] == "relax"]
    for k, r in enumerate(relax):
        left.loglog(r["seconds"] * 1e3, max(r["length_error"], 1e-16), MARKERS[k % len(MARKERS)],
                    color=f"C{k % 10}", ms=7, label=r["setting"])  # fmt: skip
    left.set_xlabel("ms per shape")
    left.set_ylabel("largest cable-length error (m)")
    left.set_title("relaxation")
    search = [r for r in rows if r["kind"] == "search"]
    for k, r in enumerate(search):
        verifies = r["lands_as_intended"]
        right.semilogx(r["seconds"], r["h"], MARKERS[k % len(MARKERS)], color=f"C{k % 10}", ms=8,
                       mfc=None if verifies else "none",
                       label=r["setting"] + ("" if verifies else " (hollow: does not verify)"))  # fmt: skip
    right.set_xlabel("seconds")
    right.set_ylabel("policy h (m), lower is more reliable")
    right.set_title("search")
    if search:
        right.axhline(0.0, color="k", lw=0.8, label="h = 0 (below it the step tips over its edge)")
    else:
        right.text(0.5, 0.5, "not searched (--no-search)", transform=right.transAxes, ha="center", va="center")
    for axes in (left, right):
        if axes.get_legend_handles_labels()[0]:
            axes.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    figure.suptitle(title)
    return _save(plt, figure, path)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help="shipped robot name or YAML file")
    parser.add_argument("--step", help="step type for the heuristic and the searches (default: the first)")
    parser.add_argument("--out", default="out", help="folder for the table, JSON and plot (default out/)")
    parser.add_argument("--repeat", type=int, default=3, metavar="N",
                        help="timed runs per relaxation setting, the median is reported (default 3)")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help="processes for the MGMC rows of the search table (default 2)")
    parser.add_argument("--no-search", action="store_true", help="relaxation rows only")
    parser.add_argument("--gravity", action="store_true",
                        help="add the rows of the modelling option gravity and the ground (onboard/physics/ground.py)")
    parser.add_argument("--json", action="store_true", help="print the rows and the recommendation as JSON")


def run(args: argparse.Namespace) -> int:
    from tensegrity_roll.onboard.app.cli_args import output_folder, print_json
    from tensegrity_roll.onboard.core.atomic import write_text_atomic
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.tools.benchmark import machine

    if args.repeat < 1 or args.workers < 1:
        raise TensegrityError(f"--repeat and --workers must be at least 1, got {args.repeat} and {args.workers}")
    out = output_folder(args.out, "--out")
    structure = load_robot(args.robot)
    step = args.step or structure.step_types[0].name
    rows = _relax_rows(structure, step, args.repeat)
    if args.gravity:
        rows += _gravity_rows(structure, step, args.repeat)
    if not args.no_search:
        rows += _search_rows(structure, step, args.workers, args.gravity)
    advice = recommend(rows)
    table = markdown(f"{structure.name} ({step})", rows, advice, machine())
    write_text_atomic(out / f"tradeoff-{structure.name}.md", table)
    report = json.dumps({"rows": rows, "recommended": advice}, indent=1)
    write_text_atomic(out / f"tradeoff-{structure.name}.json", report)
    png = None
    try:
        png = str(plot(rows, out / f"tradeoff-{structure.name}.png", f"{structure.name}: speed vs accuracy"))
    except Exception as error:
        png = f"not written: {error}"
    if args.json:
        print_json({"rows": rows, "recommended": advice, "table": str(out / f"tradeoff-{structure.name}.md"),
                    "plot": png})  # fmt: skip
    else:
        print(table)
        print(f"plot: {png}")
    return 0
