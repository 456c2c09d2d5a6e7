"""A device process in real time: a simulated world behind protocol-accurate boards and an IMU.

`DeviceProcess(world, wiring)` builds the devices a run config's bus names — on serial, the
spool board and the IMU each on a pty whose slave appears at the configured path (a symlink);
on CAN, every actuator board on the python-can bus (`udp_multicast` between processes, or
socketcan) and the IMU on a pty — and `run(stop)` serves them at `period` s on the monotonic
clock: the boards handle what the host sent, the world moves on by the wall time that passed,
the devices publish feedback, heartbeats and IMU samples. The world's clock is the devices'
clock, so a board's watchdog trips on real silence.

Fault injection (`Injection`), each once the world has landed `after_landings` times and is at
rest: the world faults (cable_break, jam, imu_dropout) and the device faults `silence` (the
boards stop talking for `seconds`), `stop_reading` (the boards stop reading the host; their
watchdog runs on) and `exit` (the port paths disappear, as an unplugged device's do, and the
process ends at once, without closing anything).

Each port link is held by a `PortLock` (`.NAME.pid` beside it): a second device process on the
same ports is refused (HalError "ports in use by pid N") instead of taking the first one's links.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tensegrity_roll.hal.backends.can_backend import widen_receive_queue
from tensegrity_roll.hal.emulators.devices import CanBoardsEmulator, SerialBoardEmulator, SerialImuEmulator
from tensegrity_roll.hal.interfaces import HalError
from tensegrity_roll.hal.world.plant import Plant

WORLD_FAULTS = ("cable_break", "jam", "imu_dropout")
DEVICE_FAULTS = ("silence", "stop_reading", "exit")
EXIT_STATUS = 70  # status of an injected device exit


@dataclass(frozen=True)
class Wiring:
    """Where the devices appear: the bus kind and its ports or channel (a run config's `hal`)."""

    kind: str  # serial | can
    imu_link: str  # path where the IMU pty's slave appears
    board_link: str | None = None  # serial: path where the spool board pty's slave appears
    interface: str = "udp_multicast"  # can
    channel: str = ""
    options: dict | None = None


@dataclass(frozen=True)
class Injection:
    kind: str  # one of WORLD_FAULTS + DEVICE_FAULTS
    after_landings: int = 0
    cable: int | None = None
    seconds: float = 0.5  # s, for imu_dropout and silence


class PortLock:
    """`.NAME.pid` beside a port link, locked (flock) by the emulator that serves the link, its pid
    inside. `claim()` refuses with HalError "ports in use by pid N" while another process holds it;
    the kernel drops the lock when its process ends however it ends (killed, `exit` injected), so
    a file left behind is stale and taken over. `release()` removes it and lets it go."""

    def __init__(self, link: Path) -> None:
        self.link, self.path = link, link.with_name(f".{link.name}.pid")
        self._fd: int | None = None

    def holder(self) -> int | None:
        """The pid written in the lock file (None when there is none or it is unreadable)."""
        try:
            return int(self.path.read_text(encoding="ascii").strip())
        except (OSError, ValueError):
            return None

    def claim(self) -> None:
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as error:
                raise HalError(f"cannot lock {self.link}: {self.path}: {error.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                pid = self.holder()
                raise HalError(f"ports in use by pid {pid if pid is not None else '(unknown)'}: {self.link} is "
                               "served by another emulator (stop it, or name other ports in the config)") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:  # its holder removed it between our open and our lock
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                self.path.unlink()
            os.close(self._fd)
            self._fd = None


class _Pty:
    """A pty whose slave is reachable at `link` (a symlink replaced atomically, removed on close),
    the link held by a `PortLock` so that a second emulator cannot take it."""

    def __init__(self, link: str) -> None:
        self.link = Path(link)
        self.link.parent.mkdir(parents=True, exist_ok=True)
        if self.link.exists() and not self.link.is_symlink():
            raise HalError(f"{self.link} exists and is not a symlink: choose another port path")
        self.lock = PortLock(self.link)
        self.lock.claim()
        try:
            self.master, self.slave = os.openpty()
        except BaseException:
            self.lock.release()
            raise
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        temporary = self.link.with_name(f".{self.link.name}.{os.getpid()}")
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        temporary.symlink_to(self.path)
        os.replace(temporary, self.link)

    def unlink(self) -> None:
        """Remove the link if it still leads to this pty, then the lock if it is still ours."""
        with contextlib.suppress(OSError):
            if self.link.is_symlink() and os.readlink(self.link) == self.path:
                self.link.unlink()
        self.lock.release()

    def close(self) -> None:
        self.unlink()
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class DeviceProcess:
    """See the module docstring."""

    def __init__(self, world: Plant, wiring: Wiring, injections: tuple[Injection, ...] = (),
                 period: float = 0.02, seed: int = 0) -> None:  # fmt: skip
        self.world, self.wiring, self.period = world, wiring, period
        self.pending = list(injections)
        self.ptys: list[_Pty] = []
        self.reading = True
        self._silent_until = -1.0
        self._landings_reported = 0
        self.cycles = 0
        self.max_gap = 0.0  # s between the starts of two cycles
        try:
            imu_pty = self._pty(wiring.imu_link)
            if wiring.kind == "serial":
                assert wiring.board_link is not None
                board_pty = self._pty(wiring.board_link)
                self.boards = [SerialBoardEmulator(world, board_pty.master, seed=seed)]
            else:
                self.boards = [CanBoardsEmulator(world, wiring.channel, wiring.interface, seed=seed,
                                                 bus_options=wiring.options)]  # fmt: skip
                widen_receive_queue(self.boards[0].bus)
            self.imu = SerialImuEmulator(world, imu_pty.master, seed=seed + 1)
        except BaseException:
            self.close()
            raise

    def _pty(self, link: str) -> _Pty:
        pty = _Pty(link)
        self.ptys.append(pty)
        return pty

    def info(self) -> dict:
        """What a host connects to (JSON-ready)."""
        info = {"pid": os.getpid(), "bus": self.wiring.kind, "robot": self.world.structure.name,
                "imu_port": self.wiring.imu_link, "imu_pty": self.ptys[0].path}  # fmt: skip
        if self.wiring.kind == "serial":
            info.update(board_port=self.wiring.board_link, board_pty=self.ptys[1].path)
        else:
            info.update(interface=self.wiring.interface, channel=self.wiring.channel, options=self.wiring.options or {},
                        nodes=self.boards[0].nodes)  # fmt: skip
        return info

    def run(self, stop: Callable[[], bool], report: Callable[[str], None]) -> None:
        """Serve the devices until `stop()` is true."""
        last = due = time.monotonic()
        while not stop():
            now = time.monotonic()
            self.cycle(now - last, report)
            self.cycles += 1
            self.max_gap = max(self.max_gap, now - last)
            last = now
            due = max(due + self.period, time.monotonic())
            time.sleep(max(0.0, due - time.monotonic()))

    def cycle(self, elapsed: float, report: Callable[[str], None]) -> None:
        """One cycle: read the host, move the world on by `elapsed` s, publish."""
        world = self.world
        for board in self.boards:
            board.reading = self.reading
            board.service()
        if elapsed > 0:
            world.advance(elapsed)
        silent = world.time < self._silent_until
        for board in self.boards:
            board.silent = silent
            board.publish()
        self.imu.publish()
        self._report_landings(report)
        self._inject(report)

    def _report_landings(self, report: Callable[[str], None]) -> None:
        """A line per new landing of the world: its face and when the robot came to rest there, on
        the world's clock and on the monotonic clock (which a `run` beside it shares: the landing
        latency of tools/robot_path.py)."""
        history, now = self.world.history, time.monotonic()
        while self._landings_reported < len(history):
            entry = history[self._landings_reported]
            self._landings_reported += 1
            ago = self.world.time - entry.get("rested", entry["time"])
            report(f"landed on {list(self.world.structure.faces[entry['base']].nodes)} at rest since "
                   f"{self.world.time - ago:.3f} s (monotonic {now - ago:.3f})")  # fmt: skip

    def _inject(self, report: Callable[[str], None]) -> None:
        ready = [i for i in self.pending if self.world.landings >= i.after_landings and self.world.at_rest]
        for injection in ready:
            self.pending.remove(injection)
            cable = "" if injection.cable is None else " {}-{}".format(*self.world.structure.cables[injection.cable])
            report(f"injected {injection.kind}{cable} at {self.world.time:.3f} s, {self.world.landings} landings")
            if injection.kind == "cable_break":
                self.world.break_cable(injection.cable)
            elif injection.kind == "jam":
                self.world.jam(injection.cable)
            elif injection.kind == "imu_dropout":
                self.world.imu_dropout(injection.seconds)
            elif injection.kind == "silence":
                self._silent_until = self.world.time + injection.seconds
            elif injection.kind == "stop_reading":
                self.reading = False
            elif injection.kind == "exit":
                self._vanish()

    def _vanish(self) -> None:
        """The devices vanish as an unplugged USB device does: their port paths disappear (a link
        left behind would point at a pty number the system gives to the next process that asks),
        then the process ends at once, closing nothing and saying nothing."""
        for pty in self.ptys:
            pty.unlink()
        os._exit(EXIT_STATUS)

    def close(self) -> None:
        for board in getattr(self, "boards", []):
            if isinstance(board, CanBoardsEmulator):
                board.close()
        for pty in self.ptys:
            pty.close()
        self.ptys.clear()
