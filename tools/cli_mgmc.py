"""`tensegrity mgmc NAME --step TYPE --generations G --samples S --delta METRES --seed N ...`."""

from __future__ import annotations

import argparse

from tensegrity_roll.onboard.app.arg_types import SEED, SEED_MAX, int_in, max_workers

MAX_GENERATIONS = 1_000  # 33 × the paper's 30
MAX_SAMPLES = 10_000  # 20 × the paper's 500: one generation's batch is relaxed at once (memory grows with it)

EXIT_STATUS = ("exit status: 0 a policy that tips (h ≤ −margin) was found, 1 none found within the generations "
               "(the line says 'not found'), 2 bad input (one line names the problem)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from tensegrity_roll.onboard.app.commands.greedy import add_robust_arguments, add_step_arguments

    parser.epilog = EXIT_STATUS
    add_step_arguments(parser)
    add_robust_arguments(parser)
    parser.add_argument("--generations", type=int_in(1, MAX_GENERATIONS), default=30, metavar="G",
                        help="generations; each samples around the best so far (default 30, the paper's; "
                             f"at most {MAX_GENERATIONS})")
    parser.add_argument("--samples", type=int_in(1, MAX_SAMPLES), default=500, metavar="S",
                        help="actuation samples relaxed per generation, in one batch (default 500, the paper's; "
                             f"at most {MAX_SAMPLES})")
    parser.add_argument("--delta", type=float, default=0.01, metavar="METRES", help="neighbourhood half-width δd")
    parser.add_argument("--seed", type=SEED, default=0,
                        help=f"random seed in [0, {SEED_MAX}]: the same seed gives the same result")
    parser.add_argument("--workers", type=int_in(1, max_workers()), default=1,
                        help=f"processes (default 1; at most 4 × the CPUs, here {max_workers()})")
    parser.add_argument("--plot", metavar="DIR", help="write history and best-shape PNGs here (needs matplotlib)")
    parser.add_argument("--init", choices=["uniform", "greedy"], default="uniform",
                        help="first generation: uniform over the limits (paper) or around the greedy policy")
    parser.add_argument("--energy-weight", type=float, default=0.0, metavar="M_PER_J",
                        help="score h + weight × energy (default 0: the paper's h)")
    parser.add_argument("--h-target", type=float, metavar="METRES",
                        help="once h ≤ target is reached, prefer the least energy")


def run(args: argparse.Namespace) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from tensegrity_roll.onboard.app.cli_args import cable_names, output_folder, plural, print_json
    from tensegrity_roll.onboard.app.commands.greedy import (
        gravity_option,
        parse_failures,
        parse_step,
        robust_options,
        step_fields,
    )
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.core.validate import number_in
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
    from tensegrity_roll.onboard.search.prestress import prestress_check
    from tensegrity_roll.tools.mgmc import MgmcSettings, mgmc

    if not args.delta > 0:
        raise TensegrityError(f"--delta must be a positive length in metres, got {args.delta}")
    number_in(args.energy_weight, "--energy-weight", 0, 1e3, " m/J")
    if args.h_target is not None:
        number_in(args.h_target, "--h-target", -1, 1, " m")
    plot_folder = output_folder(args.plot, "--plot") if args.plot else None
    structure = load_robot(args.robot)
    choice, _, _ = parse_step(structure, args)
    broken, jammed = parse_failures(structure, args)
    margin, error = robust_options(args)
    settings = MgmcSettings(generations=args.generations, samples=args.samples, delta=args.delta,
                            seed=args.seed, energy_weight=args.energy_weight, h_target=args.h_target,
                            margin=margin, robust=error, gravity=gravity_option(args))  # fmt: skip
    reason = prestress_check(structure, broken, jammed)[1]
    if reason:  # no actuation determines the shape: nothing to sample (as greedy answers)
        return _no_prestress(args, structure.name, choice.step_type, reason, settings.as_dict())
    initial = None
    if args.init == "greedy":
        initial = greedy_search(structure, choice, GreedySettings(gravity=settings.gravity), broken=broken,
                                jammed=jammed).lengths  # fmt: skip
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as executor:
            result = mgmc(structure, choice, settings, executor=executor, workers=args.workers,
                          broken=broken, jammed=jammed, initial=initial)  # fmt: skip
    else:
        result = mgmc(structure, choice, settings, broken=broken, jammed=jammed, initial=initial)
    moved = [c for c in range(structure.n_cables) if abs(result.lengths[c] - structure.d_neutral[c]) > 1e-9]
    found = result.heuristic <= 0 and result.meets_margin  # EXIT_STATUS
    report = {
        "robot": structure.name,
        "step_type": choice.step_type,
        "status": "found" if found else "evaluations",  # results.CODES: every generation was sampled
        "lengths": result.lengths,
        "actuated": cable_names(structure, moved),
        "heuristic": result.heuristic,
        "robust_heuristic": result.robust_heuristic,
        "margin": result.margin,
        "meets_margin": result.meets_margin,
        "evaluations": result.evaluations,
        "energy": result.energy,
        **step_fields(structure, result.base, result.edge, result.landing),
        "seconds": result.seconds,
        "settings": {**settings.as_dict(), "workers": args.workers, "init": args.init},
        "history": result.history,
    }
    if plot_folder is not None:
        from tensegrity_roll.tools.plots import plot_mgmc_history, plot_shape

        step = choice.step_type or "base-" + "-".join(map(str, structure.faces[result.base].nodes))
        report["plots"] = [
            str(plot_mgmc_history(result.history, plot_folder, f"{structure.name} {step} MGMC")),
            str(plot_shape(structure, result.positions, result.base, plot_folder,
                           f"{structure.name}-{step}-best-shape")),
        ]  # fmt: skip
    if args.json:
        print_json(report)
    else:
        robust = "" if result.robust_heuristic is None else f", robust h = {result.robust_heuristic:+.4f} m"
        verdict = "found"
        if not found:
            why = "no sample tips" if result.heuristic > 0 else f"misses the margin {result.margin} m"
            verdict = f"not found ({why})"
        print(f"{structure.name} {choice.step_type}: {verdict}, h = {result.heuristic:+.4f} m{robust}, "
              f"elastic energy in the cables {result.energy:+.3f} J over the neutral shape, "
              f"{plural(result.evaluations, 'evaluation')} in {result.seconds:.2f} s")
        for png in report.get("plots", []):
            print(f"  wrote {png}")
    return 0 if found else 1


def _no_prestress(args: argparse.Namespace, robot: str, step_type: str | None, reason: str, settings: dict) -> int:
    """Report a structure with no prestressed, rigid neutral (nothing sampled); exit status 1."""
    from tensegrity_roll.onboard.app.cli_args import print_json

    if args.json:
        print_json({"robot": robot, "step_type": step_type, "status": "no_prestress", "reason": reason,
                    "heuristic": None, "evaluations": 0, "settings": settings})  # fmt: skip
    else:
        print(f"{robot} {step_type or ''}: not found ({reason}), nothing sampled")
    return 1
