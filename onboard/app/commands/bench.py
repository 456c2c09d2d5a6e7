"""`tensegrity bench [--scene FILE] [--robot NAME] [--hal sim|can-virtual|serial-pty] [--world quasi-static|dynamic]
[--steps N] [--json]`: the main job.

The simulated robot rolls toward the scene's goal through the chosen HAL (the simulated HAL, or
the real CAN / serial code against emulated devices). Without --scene, the embedded default: the
six-rod on flat ground, 10 steps toward (3, 0) m. --robot runs the scene with another robot
(`tensegrity bench --robot twelve-rod`: the default scene with the twelve-rod). --world overrides
the scene's world: the quasi-static model (default) or the dynamic MuJoCo world (needs the
`dynamic` extra).
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from tensegrity_roll.hal import RIG_KINDS
    from tensegrity_roll.hal.world import WORLDS
    from tensegrity_roll.onboard.app import exit_codes

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = exit_codes.table_text()
    parser.add_argument("--scene", help="scene: a YAML file or a shipped name, e.g. six-rod-cable-break "
                        "(default: the embedded six-rod scene)")  # fmt: skip
    parser.add_argument("--robot", help="robot instead of the scene's: a shipped name (six-rod, twelve-rod) "
                        "or a robot file")  # fmt: skip
    parser.add_argument("--hal", choices=RIG_KINDS, default="sim",
                        help="sim: the simulated HAL; can-virtual / serial-pty: the real CAN or serial code "
                             "against emulated devices (hal.rig; default sim)")
    parser.add_argument("--world", choices=WORLDS,
                        help="simulated world (default: the scene's, else quasi-static)")
    parser.add_argument("--steps", type=int, help="override the scene's number of steps")
    parser.add_argument("--out", default="runs", help="folder for the run log and the path plot (default runs/)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG of the path")
    parser.add_argument("--atlas", action="append", default=[], metavar="FILE",
                        help="extra policy library (e.g. a failure atlas) looked up before recomputing")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np
    from tensegrity_roll.onboard.app import exit_codes
    from tensegrity_roll.onboard.app.bench import run_bench
    from tensegrity_roll.onboard.app.cli_args import output_folder, print_json
    from tensegrity_roll.onboard.app.ending import ending
    from tensegrity_roll.onboard.app.named import find
    from tensegrity_roll.onboard.app.scene import load_scene
    from tensegrity_roll.onboard.app.stop_signals import StopSignals
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.policies.library import load_libraries

    if args.steps is not None and args.steps < 1:
        raise TensegrityError(f"--steps must be at least 1, got {args.steps}")
    out = output_folder(args.out, "--out")
    scene = load_scene(find("scene", args.scene) if args.scene else None, args.robot)
    progress = None if args.json else print
    world = args.world or scene.world
    libraries = load_libraries(scene.structure, args.atlas)  # a library that does not fit: one line, no header
    if not args.json:
        print(f"bench: {scene.structure.name} via {args.hal} in the {world} world, goal {scene.goal} m, "
              f"{args.steps or scene.steps} steps")
    with StopSignals() as stop:
        result = run_bench(scene, args.hal, args.steps, out, progress, [Path(p) for p in args.atlas],
                           lambda: stop.requested is not None, world, libraries)  # fmt: skip
    report = {**result.summary, "log": str(result.log), "wall_seconds": result.seconds,
              "refused_commands": result.refused}  # fmt: skip
    if not args.no_plot:
        try:
            from tensegrity_roll.tools.plots import plot_path

            png = result.log.with_suffix(".png")
            plot_path(scene.structure, result.path, [np.array(p) for p in result.polygons], scene.goal, png,
                      f"{scene.structure.name} bench ({args.hal}, {world})", result.events)  # fmt: skip
            report["path_png"] = str(png)
        except TensegrityError as error:
            report["path_png"] = None
            report["plot_note"] = str(error)
    if args.json:
        print_json({k: v for k, v in report.items()})
    else:
        x, y = report["final_position"]
        words = ending(report["outcome"], report["steps_completed"], report["steps_attempted"],
                       args.steps or scene.steps, stop.requested)  # fmt: skip
        print(f"{words}: {report['landings']} landings, {report['failures_detected']} failures detected, "
              f"{report['recomputes']} recomputes")
        print(f"  final GCoM ({x:+.3f}, {y:+.3f}) m, travelled {report['distance_travelled']:.3f} m, "
              f"{result.simulated:.1f} s simulated in {result.seconds:.2f} s")
        if result.events:
            print(f"  faults seen: {'; '.join(event['label'] for event in result.events)}")
        print(f"  log {report['log']}" + (f", path {report['path_png']}" if report.get("path_png") else ""))
        if report.get("plot_note"):
            print(f"  path PNG skipped: {report['plot_note']}")
    if stop.exit_code is not None:
        return stop.exit_code
    idle = report["steps_completed"] == 0 and report["outcome"] != "goal reached"  # (at the goal from the start)
    if idle or report["refused_commands"] > 0:
        return exit_codes.INCOMPLETE
    code = exit_codes.for_outcome(report["outcome"])
    return code if code in (exit_codes.DEVICE_FAULT, exit_codes.ESTOP) else exit_codes.OK
