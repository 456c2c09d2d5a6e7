"""One registry of HAL backends: picked by name, built from a config mapping.

Every command that opens a HAL (`run`, `bench`, `emulate`, `hw`) names the backend the same way,
a mapping with `kind` and the backend's options — the run config's `hal:` and `imu:` sections::

    hal: {kind: can, interface: socketcan, channel: can0, bitrate: 1000000}
    hal: {kind: serial, port: /dev/ttyACM0}
    imu: {kind: serial, port: /dev/ttyUSB0, baudrate: 921600}     # kind defaults to serial

| kind | actuators | IMU | options |
|---|---|---|---|
| `serial` | `SerialActuators` (pyserial) | `SerialImu` | port (required), baudrate, max_speed |
| `can` | `CanActuators` (python-can) | — | interface, channel, bitrate, options, max_speed |
| `sim` | `SimActuators` on a simulated robot | `SimImu` | max_speed (needs the plant) |

As python-can's own interface table, a backend's module is imported only when it is built, so
reading this table costs nothing. `hal.rig` builds the bench setups (`sim`, `can-virtual`,
`serial-pty`) from these same entries. A bad config is one `TensegrityError` naming the key.
To add a bus: write its `Actuators` subclass in this folder, a `_open_*` function and a row in
`ACTUATORS` (and `IMUS` if it carries the IMU).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.core.validate import finite_number

if TYPE_CHECKING:
    from tensegrity_roll.hal.interfaces import Actuators, Imu
    from tensegrity_roll.hal.world.plant import Plant
    from tensegrity_roll.onboard.model.structure import Structure

REQUIRED = object()  # an option's default when the config must give it
Clock = Callable[[], float]  # s


def text(value: Any, where: str) -> str:
    if not isinstance(value, str | int) or isinstance(value, bool) or value == "":
        raise TensegrityError(f"{where} must be a name or path, got {value!r}")
    return str(value)


def whole(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise TensegrityError(f"{where} must be a whole number ≥ 1, got {value!r}")
    return value


def speed(value: Any, where: str) -> float:
    number = finite_number(value, where, TensegrityError)
    if not 0 < number <= 1.0:
        raise TensegrityError(f"{where} must be in (0, 1] m/s, got {number}")
    return number


def mapping(value: Any, where: str) -> dict:
    if not isinstance(value, Mapping):
        raise TensegrityError(f"{where} must be a mapping, got {value!r}")
    return dict(value)


@dataclass(frozen=True)
class Option:
    name: str
    convert: Callable[[Any, str], Any]  # (config value, where) -> value, or TensegrityError naming `where`
    default: Any  # or REQUIRED
    help: str


@dataclass(frozen=True)
class Backend:
    """One kind of HAL: its options and how to open it (`open(structure, options, clock, plant)`)."""

    kind: str
    summary: str
    options: tuple[Option, ...]
    open: Callable[..., Any]
    needs_plant: bool = False  # builds on a simulated robot (bench only)


def _open_can(structure: Structure, options: dict, clock: Clock, plant: Plant | None) -> Actuators:
    from tensegrity_roll.hal.backends.can_backend import CanActuators

    return CanActuators(structure.d_min, structure.d_max, channel=options["channel"], interface=options["interface"],
                        bitrate=options["bitrate"], max_speed=options["max_speed"], clock=clock,
                        bus_options=options["options"])  # fmt: skip


def _open_serial(structure: Structure, options: dict, clock: Clock, plant: Plant | None) -> Actuators:
    from tensegrity_roll.hal.backends.serial_backend import SerialActuators

    return SerialActuators(structure.d_min, structure.d_max, url=options["port"], baudrate=options["baudrate"],
                           max_speed=options["max_speed"], clock=clock)  # fmt: skip


def _open_sim(structure: Structure, options: dict, clock: Clock, plant: Plant | None) -> Actuators:
    from tensegrity_roll.hal.backends.sim_hal import SimActuators

    return SimActuators(plant, max_speed=options["max_speed"], clock=clock)


def _open_serial_imu(options: dict, plant: Plant | None) -> Imu:
    from tensegrity_roll.hal.backends.serial_backend import SerialImu

    return SerialImu(options["port"], options["baudrate"])


def _open_sim_imu(options: dict, plant: Plant | None) -> Imu:
    from tensegrity_roll.hal.backends.sim_hal import SimImu

    return SimImu(plant)


PORT = Option("port", text, REQUIRED, "serial device path or pyserial URL (a pty's slave path for an emulator)")
BAUDRATE = Option("baudrate", whole, 921_600, "bit/s")
MAX_SPEED = Option("max_speed", speed, 0.05, "m/s, the host's rate limit per cable")
ACTUATORS: dict[str, Backend] = {
    "serial": Backend("serial", "one spool board on a serial port", (PORT, BAUDRATE, MAX_SPEED), _open_serial),
    "can": Backend("can", "CAN bus through python-can", (
        Option("interface", text, "socketcan", "python-can interface (socketcan, virtual, udp_multicast, ...)"),
        Option("channel", text, "can0", "python-can channel"),
        Option("bitrate", whole, 1_000_000, "bit/s"),
        Option("options", mapping, {}, "more keyword arguments for can.Bus (e.g. port for udp_multicast)"),
        MAX_SPEED,
    ), _open_can),
    "sim": Backend("sim", "straight on the simulated robot", (MAX_SPEED,), _open_sim, needs_plant=True),
}  # fmt: skip
IMUS: dict[str, Backend] = {
    "serial": Backend("serial", "IMU on a serial port", (PORT, BAUDRATE), _open_serial_imu),
    "sim": Backend("sim", "the simulated robot's IMU", (), _open_sim_imu, needs_plant=True),
}


def parse(spec: Any, table: Mapping[str, Backend], where: str, default_kind: str | None = None,
          plant: bool = False) -> tuple[Backend, dict[str, Any]]:  # fmt: skip
    """(backend, options with defaults filled and types converted) of a config mapping.

    `where` names the section in errors ("run config: hal"); `plant` says whether a simulated
    robot is at hand (else `sim` is refused). Keys another backend of `table` knows are ignored
    (one config may carry the options of several); keys none knows are an error.
    """
    if spec is None:
        spec = {}
    if not isinstance(spec, Mapping):
        raise TensegrityError(f"{where} must be a mapping with 'kind', got {spec!r}")
    usable = [kind for kind, backend in table.items() if plant or not backend.needs_plant]
    kind = spec.get("kind", default_kind)
    if kind not in usable:
        choices = " or ".join(f"'{k}'" for k in usable)
        raise TensegrityError(f"{where}.kind must be {choices}" + ("" if kind is None else f", got {kind!r}"))
    known = {"kind"} | {option.name for backend in table.values() for option in backend.options}
    unknown = sorted(set(spec) - known)
    if unknown:
        raise TensegrityError(f"{where}: unknown key {unknown[0]!r}")
    backend, options = table[kind], {}
    for option in backend.options:
        value = spec.get(option.name, option.default)
        if value is REQUIRED:
            raise TensegrityError(f"{where}.{option.name} is required for a {kind} HAL")
        options[option.name] = option.convert(value, f"{where}.{option.name}")
    return backend, options


def actuators_from_config(spec: Any, structure: Structure, clock: Clock,
                          plant: Plant | None = None, where: str = "hal") -> Actuators:  # fmt: skip
    """Unconfigured `Actuators` of the backend `spec` names (see the module docstring)."""
    backend, options = parse(spec, ACTUATORS, where, plant=plant is not None)
    return backend.open(structure, options, clock, plant)


def imu_from_config(spec: Any, plant: Plant | None = None, where: str = "imu") -> Imu:
    """The `Imu` of the backend `spec` names (kind defaults to serial; opened at once)."""
    backend, options = parse(spec, IMUS, where, default_kind="serial", plant=plant is not None)
    return backend.open(options, plant)
