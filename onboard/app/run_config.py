"""Run configs (YAML): the robot, the buses it is wired to, the goal. Shared by `run` and `emulate`.

    robot: six-rod                     # shipped name or robot file
    library: my-library.yaml           # optional; default the shipped one
    atlas: [atlas/six-rod.yaml]        # optional failure atlases, looked up before any recompute
    goal: [3.0, 0.0]                   # m, each within ±1000
    steps: 10
    start: [0, 4, 8]                   # optional: the base polygon; default identified from the IMU at rest
    hal:                               # a backend of hal.backends.registry
      kind: serial                     # serial | can
      port: /dev/ttyACM0               # serial: the spool board
      baudrate: 921600
      interface: socketcan             # can: python-can interface (udp_multicast between processes)
      channel: can0
      bitrate: 1000000
      options: {port: 43113}           # can: more keyword arguments for can.Bus
      max_speed: 0.05                  # m/s, the host's rate limit per cable
    imu: {port: /dev/ttyUSB0, baudrate: 921600}   # the IMU's own serial port (on either bus)
    rate_hz: 50                        # Hz, 30 to 500: three ticks in the boards' 0.1 s watchdog
    log: runs/                         # folder for the JSON-lines log
    calibration: calibration.yaml      # optional: per-cable length offsets and tension zeros, beside the
                                       #   config (tensegrity hw calibrate); the HAL applies them
    detector: {tip_tilt_deg: 15}       # optional detector threshold overrides
    stepper: {deform: 20, rotate: 4}   # optional state timeouts, s (deform rotate strike recover)
    controller: {fault_give_up: 10}    # optional numbers of ControllerConfig (goal_radius, recompute_budget,
                                       #   fault_give_up, max_fault_entries), SI
    command: {deform_speed: 0.04}      # optional numbers of CommandConfig (deform_speed, at_target_tolerance,
                                       #   deform_settle)
    monitor: {jam_time: 0.6}           # optional numbers of MonitorConfig (predict_period, jam_time, …)

Shipped configs (`onboard/app/configs/`, found by name: `--config six-rod-serial`) run as they
are against `tensegrity emulate --config` of the same name; their ports are `{runtime}/NAME`, in
this user's own folder (`runtime_dir`: $TENSEGRITY_RUNTIME_DIR, $XDG_RUNTIME_DIR/tensegrity or
/tmp/tensegrity-UID), resolved here. Unknown keys are an error naming them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tensegrity_roll.hal.backends.registry import ACTUATORS, IMUS, parse
from tensegrity_roll.hal.wire.can_protocol import WATCHDOG_TIMEOUT
from tensegrity_roll.onboard.app.cli_args import read_data_file, robot_and_start
from tensegrity_roll.onboard.app.named import find
from tensegrity_roll.onboard.app.runtime_dir import resolve_ports
from tensegrity_roll.onboard.autonomy.command import CommandConfig
from tensegrity_roll.onboard.autonomy.controller import ControllerConfig
from tensegrity_roll.onboard.autonomy.failure_monitor import MonitorConfig
from tensegrity_roll.onboard.autonomy.imu_detect import DetectorConfig
from tensegrity_roll.onboard.autonomy.stepper import StepperConfig
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.validate import finite_number, point
from tensegrity_roll.onboard.model.structure import Structure

FEEDS_PER_WATCHDOG = 3  # SETPOINTs a tick period must fit in the boards' watchdog timeout (rate_hz ≥ 30)
MAX_SETTING = 1e6  # the largest number a controller, command or monitor setting takes (SI): beyond, a typo
KEYS = {"robot", "library", "atlas", "goal", "steps", "start", "hal", "imu", "rate_hz", "log", "detector",
        "stepper", "controller", "command", "monitor", "description", "calibration"}  # fmt: skip


@dataclass(frozen=True)
class BusSpec:
    """Where the actuators and the IMU are wired: the `hal:` and `imu:` sections as the backend
    registry parsed them (`hal.backends.registry`: defaults filled, values checked)."""

    hal: dict[str, Any]  # kind and the options of that backend
    imu: dict[str, Any]

    @property
    def kind(self) -> str:  # serial | can
        return self.hal["kind"]

    @property
    def port(self) -> str | None:  # serial: the spool board's port
        return self.hal.get("port")

    @property
    def baudrate(self) -> int:
        return self.hal.get("baudrate", 921_600)

    @property
    def interface(self) -> str:  # can
        return self.hal.get("interface", "socketcan")

    @property
    def channel(self) -> str:
        return self.hal.get("channel", "can0")

    @property
    def bitrate(self) -> int:
        return self.hal.get("bitrate", 1_000_000)

    @property
    def options(self) -> dict[str, Any]:  # can: more keyword arguments for can.Bus
        return self.hal.get("options", {})

    @property
    def max_speed(self) -> float:  # m/s
        return self.hal["max_speed"]

    @property
    def imu_port(self) -> str:
        return self.imu["port"]

    @property
    def imu_baudrate(self) -> int:
        return self.imu["baudrate"]


@dataclass(frozen=True)
class RunConfig:
    structure: Structure
    bus: BusSpec
    library: str | None = None
    atlas: tuple[str, ...] = ()
    start: int | None = None
    rate_hz: float = 50.0
    log: Path = Path("runs")
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    source: str = ""
    calibration: Path | None = None  # the calibration file (hal/calibration.py)


def _mapping(value: Any, where: str) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise TensegrityError(f"run config: {where} must be a mapping")
    return value


def _unknown(data: dict, known: set[str], where: str) -> None:
    unknown = set(data) - known
    if unknown:
        raise TensegrityError(f"run config: unknown {where}key(s) {', '.join(sorted(map(str, unknown)))}")


def _integer(value: Any, where: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise TensegrityError(f"run config: {where} must be a whole number ≥ {low}, got {value!r}")
    return value


def _bus(hal: Any, imu: Any) -> BusSpec:
    actuators, hal_options = parse(resolve_ports(hal), ACTUATORS, "run config: hal")
    sensor, imu_options = parse(resolve_ports(imu), IMUS, "run config: imu", default_kind="serial")
    return BusSpec({"kind": actuators.kind, **hal_options}, {"kind": sensor.kind, **imu_options})


def _numbers(cls: type, data: dict, where: str) -> dict[str, float | int]:
    """The positive numeric fields of dataclass `cls` that `data` sets (ints stay ints; the step
    count is `steps`, not controller.max_steps)."""
    fields = {f.name: f.type for f in dataclasses.fields(cls)
              if f.type in ("float", "int", float, int) and f.name != "max_steps"}  # fmt: skip
    _unknown(data, set(fields), f"{where} ")
    values: dict[str, float | int] = {}
    for key, value in data.items():
        if fields[key] in ("int", int):
            values[key] = _integer(value, f"{where}.{key}", 1)
            continue
        values[key] = finite_number(value, f"run config: {where}.{key}", TensegrityError)
        if not 0 < values[key] <= MAX_SETTING:
            raise TensegrityError(f"run config: {where}.{key} must be positive and at most {MAX_SETTING:g}, "
                                  f"got {value!r}")  # fmt: skip
    return values


def _controller(data: dict) -> ControllerConfig:
    target = point(data.get("goal", [3.0, 0.0]), "run config: goal")
    sections = {key: _mapping(data.get(key), key) for key in ("controller", "command", "monitor", "detector")}
    return ControllerConfig(goal=target, max_steps=_integer(data.get("steps", 10), "steps", 1),  # type: ignore[arg-type]
                            detector=DetectorConfig.from_dict(sections["detector"]),
                            stepper=StepperConfig.from_dict(data.get("stepper")),
                            command=CommandConfig(**_numbers(CommandConfig, sections["command"], "command")),
                            monitor=MonitorConfig(**_numbers(MonitorConfig, sections["monitor"], "monitor")),
                            background=True,  # the robot runs in real time: planning beside the loop
                            **_numbers(ControllerConfig, sections["controller"], "controller"))  # fmt: skip


def load_run_config(text: str) -> RunConfig:
    """The run config named by `text` (a file, or a shipped config's name)."""
    path = find("config", text)
    data = read_data_file(path)
    if not isinstance(data, dict):
        raise TensegrityError(f"run config {str(path)!r}: top level must be a mapping")
    _unknown(data, KEYS, "")
    structure, start = robot_and_start(data, "run config")
    rate = finite_number(data.get("rate_hz", 50), "run config: rate_hz", TensegrityError)
    if not 1 <= rate <= 500:
        raise TensegrityError(f"run config: rate_hz must be in [1, 500], got {rate}")
    _feeds_the_watchdog(rate)
    atlas = data.get("atlas") or []
    if not isinstance(atlas, list):
        raise TensegrityError("run config: atlas must be a list of library files")
    controller = _controller(data)
    return RunConfig(structure=structure, bus=_bus(data.get("hal"), data.get("imu")),
                     library=str(data["library"]) if data.get("library") else None,
                     atlas=tuple(str(a) for a in atlas), start=start, rate_hz=rate,
                     log=Path(str(data.get("log", "runs"))), controller=controller, source=str(path),
                     calibration=_beside(path, data.get("calibration")))  # fmt: skip


def _feeds_the_watchdog(rate: float) -> None:
    """TensegrityError unless a tick period (1/`rate` s) leaves `FEEDS_PER_WATCHDOG` SETPOINTs in
    the boards' watchdog timeout, so that a tick late by a period does not trip it."""
    lowest = FEEDS_PER_WATCHDOG / WATCHDOG_TIMEOUT
    if rate < lowest:
        raise TensegrityError(f"run config: rate_hz {rate:g} gives a {1 / rate:g} s tick period, too long for "
                              f"the boards' {WATCHDOG_TIMEOUT:g} s watchdog: rate_hz must be at least {lowest:g}")


def _beside(config: Path | str, name: Any) -> Path | None:
    """A file the config names, relative to the config's folder (None when not named)."""
    return Path(config).parent / str(name) if name else None
