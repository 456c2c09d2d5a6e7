"""`tensegrity run --config FILE`: drive the real robot (HAL chosen in the config: CAN or serial).

Config (YAML)::

    robot: six-rod
    library: policies/library/six-rod.yaml     # optional; default the shipped one
    atlas: [atlas/six-rod.yaml]                 # optional failure atlases (tools.atlas)
    goal: [3.0, 0.0]
    steps: 10
    start: [0, 4, 8]                            # the base polygon it stands on
    hal:
      kind: can                                 # can | serial
      interface: socketcan                      # python-can interface (can)
      channel: can0
      bitrate: 1000000
      port: /dev/ttyACM0                        # serial spool board (serial)
    imu: {port: /dev/ttyUSB0, baudrate: 921600}
    rate_hz: 50
    log: runs/                                  # JSON-lines log folder
    calibration: calibration.yaml               # optional, beside the config (tensegrity hw calibrate)
    detector: {tip_tilt_deg: 15}                # optional threshold overrides
    stepper: {deform: 20, rotate: 4}            # optional state timeouts, s (deform rotate strike recover)

Runs a fixed-rate loop on the monotonic clock; Ctrl-C or SIGTERM holds every actuator and shuts
the HAL down before exiting.
"""

from __future__ import annotations

import argparse

HELP = "run on the robot with the HAL named in a config file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help="run config YAML")
    parser.add_argument("--max-seconds", type=float, default=3600.0, help="stop after this long")


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from tensegrity_roll.hal.backends.can_backend import CanActuators
    from tensegrity_roll.hal.backends.serial_backend import SerialActuators, SerialImu
    from tensegrity_roll.hal.calibration import load_calibration
    from tensegrity_roll.hal.interfaces import install_signal_handlers
    from tensegrity_roll.onboard.app.cli_args import print_json, read_data_file
    from tensegrity_roll.onboard.autonomy.controller import Controller, ControllerConfig
    from tensegrity_roll.onboard.autonomy.imu_detect import DetectorConfig
    from tensegrity_roll.onboard.autonomy.runlog import RunLog
    from tensegrity_roll.onboard.autonomy.stepper import StepperConfig
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics.stability import face_index
    from tensegrity_roll.policies.library import load_library, load_shipped_library

    config = read_data_file(args.config)
    if not isinstance(config, dict):
        raise TensegrityError("run config: top level must be a mapping")
    structure = load_robot(str(config.get("robot", "six-rod")))
    library = load_library(config["library"], structure) if config.get("library") else load_shipped_library(structure)
    for atlas in config.get("atlas", []) or []:  # failure atlases: looked up before any onboard recompute
        for policy in load_library(atlas, structure).policies:
            library.add(policy)
    hal_spec = config.get("hal") or {}
    imu_spec = config.get("imu") or {}
    if "start" not in config:
        raise TensegrityError("run config: 'start' (the base polygon the robot stands on) is required")
    start = face_index(structure, config["start"])
    rate = float(config.get("rate_hz", 50))
    if not 1 <= rate <= 500:
        raise TensegrityError(f"run config: rate_hz must be in [1, 500], got {rate}")
    clock = time.monotonic
    kind = hal_spec.get("kind")
    if kind == "can":
        actuators = CanActuators(structure.d_min, structure.d_max, channel=str(hal_spec.get("channel", "can0")),
                                 interface=str(hal_spec.get("interface", "socketcan")),
                                 bitrate=int(hal_spec.get("bitrate", 1_000_000)), clock=clock)  # fmt: skip
    elif kind == "serial":
        if "port" not in hal_spec:
            raise TensegrityError("run config: hal.port is required for a serial HAL")
        actuators = SerialActuators(structure.d_min, structure.d_max, url=str(hal_spec["port"]), clock=clock)
    else:
        raise TensegrityError("run config: hal.kind must be 'can' or 'serial'")
    if "port" not in imu_spec:
        raise TensegrityError("run config: imu.port is required")
    imu = SerialImu(str(imu_spec["port"]), int(imu_spec.get("baudrate", 921_600)))
    if config.get("calibration"):  # per-cable length offsets and tension zeros (`tensegrity hw calibrate`)
        calibration = Path(args.config).resolve().parent / str(config["calibration"])
        actuators.calibration = load_calibration(calibration, structure.name, structure.n_cables)
    install_signal_handlers(actuators)
    log = RunLog(Path(config.get("log", "runs")) / f"robot-{time.strftime('%Y%m%d-%H%M%S')}.jsonl")
    try:
        actuators.configure()
        actuators.activate()
        goal = config.get("goal", [3.0, 0.0])
        settings = ControllerConfig(goal=(float(goal[0]), float(goal[1])), max_steps=int(config.get("steps", 10)),
                                    detector=DetectorConfig.from_dict(config.get("detector", {})),
                                    stepper=StepperConfig.from_dict(config.get("stepper")))  # fmt: skip
        controller = Controller(structure, library, actuators, imu, log, start, settings)
        period, began = 1.0 / rate, clock()
        next_tick = began
        while controller.done is None and clock() - began < args.max_seconds:
            controller.tick(clock())
            next_tick += period
            time.sleep(max(0.0, next_tick - clock()))
        print_json(controller.summary())
    finally:
        actuators.shutdown()
        imu.close()
        log.close()
    return 0
