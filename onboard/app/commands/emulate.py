"""`tensegrity emulate --config NAME|FILE`: the robot's devices as a separate process, in real time.

The simulated world (quasi-static; `--world dynamic` for the MuJoCo world where installed) behind
protocol-accurate boards and IMU, wired as the run config's `hal` and `imu` name them: on serial,
ptys whose slaves appear at `hal.port` and `imu.port` (symlinks); on CAN, the boards on
`hal.interface`/`hal.channel` (udp_multicast between processes, socketcan where the kernel has
vcan) and the IMU on a pty at `imu.port`. So `tensegrity run --config NAME` in another terminal
drives it as it would the robot.

When the ports are ready it writes `--info FILE` (JSON, atomically) and prints one line
`emulate: ready {...}` with the same JSON. Faults come from the scene (`faults:`, `at_step` k:
after k − 1 landings, at rest — the moment bench injects it, before step k, when every step lands
once; the devices see landings, not steps) and from `--inject KIND[:ARG]@LANDINGS` (repeatable): cable_break:I-J,
jam:I-J, imu_dropout:SECONDS, silence:SECONDS (the boards stop talking), stop_reading (the boards
stop reading the host), exit (the process ends at once, status 70). Each injection prints a line.
SIGINT or SIGTERM ends it cleanly (ports closed, symlinks removed, status 0). A second emulator
on the same ports is refused ("ports in use by pid N", status 2): each link has a lock beside it.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from tensegrity_roll.onboard.app.arg_types import SEED

if TYPE_CHECKING:
    from tensegrity_roll.hal.emulators.realtime import Injection
    from tensegrity_roll.hal.world.plant import Plant
    from tensegrity_roll.onboard.app.scene import Scene
    from tensegrity_roll.onboard.model.structure import Structure


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="six-rod-serial", help="run config naming the bus and ports "
                        "(a YAML file or a shipped name; default six-rod-serial)")  # fmt: skip
    parser.add_argument("--scene", help="scene for the world: start, ground, IMU noise, faults (file or shipped name)")
    parser.add_argument("--world", choices=["quasi-static", "dynamic"], help="the simulated world (default: the "
                        "scene's `world`)")  # fmt: skip
    parser.add_argument("--inject", action="append", default=[], metavar="KIND[:ARG]@LANDINGS",
                        help="inject a fault after this many landings (see above); repeatable")
    parser.add_argument("--info", help="write the ports / channel to this JSON file when ready")
    parser.add_argument("--actuator-speed", type=float, default=0.05, help="actuator speed of the world, m/s")
    parser.add_argument("--seed", type=SEED, default=0, help="seed of the world's sensor noise")
    parser.add_argument("--max-seconds", type=float, default=86_400.0, help="end after this long (s)")


def parse_injection(text: str, structure: Structure) -> Injection:
    """'KIND[:ARG]@LANDINGS' as an `Injection`; TensegrityError naming what is wrong."""
    from tensegrity_roll.hal.emulators.realtime import DEVICE_FAULTS, WORLD_FAULTS, Injection
    from tensegrity_roll.onboard.app.cli_args import cable_of
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.core.validate import finite_number

    head, at, landings = text.partition("@")
    kind, _, argument = head.partition(":")
    if not at or not landings.strip().isdigit():
        raise TensegrityError(f"--inject {text!r}: expected KIND[:ARG]@LANDINGS (a whole number of landings)")
    if kind not in WORLD_FAULTS + DEVICE_FAULTS:
        raise TensegrityError(f"--inject {text!r}: kind must be one of {', '.join(WORLD_FAULTS + DEVICE_FAULTS)}")
    after = int(landings)
    if kind in ("cable_break", "jam"):
        return Injection(kind, after, cable=cable_of(structure, argument))
    if kind in ("imu_dropout", "silence"):
        seconds = finite_number(argument or "0.5", f"--inject {text!r}: seconds")
        if seconds <= 0:
            raise TensegrityError(f"--inject {text!r}: seconds must be positive")
        return Injection(kind, after, seconds=seconds)
    if argument:
        raise TensegrityError(f"--inject {text!r}: {kind} takes no argument")
    return Injection(kind, after)


def _world(name: str, scene: Scene | None, structure: Structure, actuator_speed: float, seed: int) -> Plant:
    """The simulated world `name` (`hal.world.factory`) as the scene describes it (defaults without
    a scene). The dynamic world needs the `dynamic` extra (mujoco): without it, one clear line."""
    from tensegrity_roll.hal.world.factory import make_world
    from tensegrity_roll.hal.world.quasi_static import SimConfig
    from tensegrity_roll.onboard.core.errors import TensegrityError

    values = {"actuator_speed": actuator_speed, "seed": seed}
    if scene is not None:
        values.update(accel_noise=scene.accel_noise, gyro_noise=scene.gyro_noise, incline=scene.incline,
                      incline_direction=scene.incline_direction)  # fmt: skip
    try:
        return make_world(name, structure, scene.start if scene is not None else None, SimConfig(**values))
    except ImportError as error:
        raise TensegrityError(f"the {name} world is not available: {error} (install the `dynamic` extra)") from None


def run(args: argparse.Namespace) -> int:
    import json
    import math

    from tensegrity_roll.hal.emulators.realtime import DeviceProcess, Injection, Wiring
    from tensegrity_roll.onboard.app.named import find
    from tensegrity_roll.onboard.app.run_config import load_run_config
    from tensegrity_roll.onboard.app.scene import load_scene
    from tensegrity_roll.onboard.app.stop_signals import StopSignals
    from tensegrity_roll.onboard.core.atomic import writable_file, write_text_atomic
    from tensegrity_roll.onboard.core.errors import TensegrityError

    if not (math.isfinite(args.actuator_speed) and 0 < args.actuator_speed <= 1.0):
        raise TensegrityError(f"--actuator-speed must be in (0, 1] m/s, got {args.actuator_speed}")
    if not (math.isfinite(args.max_seconds) and args.max_seconds > 0):
        raise TensegrityError(f"--max-seconds must be a positive number, got {args.max_seconds}")
    if args.info:
        writable_file(args.info, "--info")  # before the devices start
    config = load_run_config(args.config)
    structure = config.structure
    scene = load_scene(find("scene", args.scene)) if args.scene else None
    if scene is not None and scene.structure.name != structure.name:
        raise TensegrityError(f"scene robot {scene.structure.name!r} is not the config's robot {structure.name!r}")
    injections = [parse_injection(text, structure) for text in args.inject]
    if scene is not None:
        injections += [Injection(f.kind, f.at_step - 1, f.cable, f.duration) for f in scene.faults]
    world = _world(args.world or (scene.world if scene is not None else "quasi-static"), scene, structure,
                   args.actuator_speed, args.seed)  # fmt: skip
    bus = config.bus
    wiring = Wiring(kind=bus.kind, imu_link=bus.imu_port, board_link=bus.port, interface=bus.interface,
                    channel=bus.channel, options=bus.options)  # fmt: skip
    with StopSignals() as stop:
        devices = DeviceProcess(world, wiring, tuple(injections), seed=args.seed)
        try:
            info = devices.info()
            if args.info:
                write_text_atomic(args.info, json.dumps(info) + "\n")
            print(f"emulate: ready {json.dumps(info)}", flush=True)
            began = world.time

            def report(line: str) -> None:
                print(f"emulate: {line}", flush=True)

            devices.run(lambda: stop.requested is not None or world.time - began > args.max_seconds, report)
        finally:
            devices.close()
    print(f"emulate: stopped after {world.time:.1f} s, {world.landings} landings, {devices.cycles} cycles, "
          f"longest gap between cycles {devices.max_gap:.3f} s", flush=True)
    return 0
