"""The robot path in separate processes: `tensegrity emulate` and `tensegrity run` over a pty or
udp_multicast, with device faults. The harness of the real-process tests and of the figures.

    python -m tensegrity_roll.tools.robot_path [--json]

runs every scenario (nominal runs of both robots on both buses; the emulator killed, stopped for
1 s, a cable broken in it, the run sent SIGTERM, and device faults injected: boards that stop
reading, fall silent for 1 s, or exit; the six-rod in the dynamic world) and prints steps,
detection and landing latencies and exit statuses.
Everything is synchronised on events: the emulator's `--info` file, the run's progress lines on
standard error; latencies are measured on the monotonic clock, which both processes share.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import yaml
from tensegrity_roll.onboard.app.named import find
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.onboard.autonomy.runlog import read_log
from tensegrity_roll.onboard.core.yaml_text import load_yaml
from tensegrity_roll.tools.tool_main import one_line_errors

CLI = [sys.executable, "-m", "tensegrity_roll.onboard"]
SPEED = 0.12  # m/s: actuators and deformation in these runs (the shipped default is slower)
_COUNTER = itertools.count()


def unique_channel() -> tuple[str, int]:
    """A udp_multicast group and port of this process's own (several suites share the machine)."""
    n = os.getpid() * 64 + next(_COUNTER)
    return f"239.{74 + (n >> 16) % 100}.{(n >> 8) & 0xFF}.{n & 0xFF}", 20_000 + n % 40_000


# On a loaded machine the processes are descheduled for longer than the 60 ms stale-feedback and
# 100 ms watchdog limits, again and again: each stall is a FAULT that clears. The scenarios let
# the run ride those out (they test what happens, not how soon), unless one sets its own.
LOAD_TOLERANT = {"max_fault_entries": 1_000_000, "fault_give_up": 60.0}
HANG = 600.0  # s: a scenario's output or exit not seen this long is a hang, whatever the load


def scenario_config(robot: str, bus: str, folder: Path, steps: int, **controller: float) -> Path:
    """A copy of the shipped `<robot>-<bus>` config with its ports in `folder` (serial) or a
    channel of its own (CAN), `steps` steps, faster actuators, the log in `folder`; `controller`
    sets numbers of ControllerConfig (e.g. fault_give_up) over `LOAD_TOLERANT`."""
    data = load_yaml(find("config", f"{robot}-{bus}").read_text(encoding="utf-8"))
    data["steps"] = steps
    data["log"] = str(folder / "logs")
    data["imu"]["port"] = str(folder / "imu")
    data["hal"]["max_speed"] = SPEED
    data["command"] = {"deform_speed": SPEED}
    data["controller"] = {**LOAD_TOLERANT, **controller}
    if bus == "serial":
        data["hal"]["port"] = str(folder / "board")
    else:
        group, port = unique_channel()
        data["hal"]["channel"], data["hal"]["options"] = group, {"port": port}
    path = folder / f"{robot}-{bus}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


PRIORITY = -10  # nice value of the emulator and the run: real-time processes, as on the robot


def real_time_priority(pid: int) -> None:
    """Raise process `pid` to `PRIORITY` (the 50 Hz loop and the 100 ms device watchdogs starve
    beside busy processes at equal priority: at load 15 the run's loop ticked at 2 Hz). Needs the
    privilege to raise priority (root or CAP_SYS_NICE); without it the process keeps its own."""
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, pid, PRIORITY)


class Child:
    """A child process whose output lines are read in the background, time-stamped (monotonic)."""

    def __init__(self, args: list[str], stream: str) -> None:
        self.process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        real_time_priority(self.process.pid)
        self.lines: queue.Queue[tuple[float, str | None]] = queue.Queue()
        self.ended = False  # the watched output has ended (its end was read)
        self.peer: Child | None = None  # the other process of a pair: its state goes into a failed wait's message
        self.seen: list[tuple[float, str]] = []
        self.other: list[str] = []
        watched = self.process.stdout if stream == "stdout" else self.process.stderr
        unwatched = self.process.stderr if stream == "stdout" else self.process.stdout
        threading.Thread(target=self._pump, args=(watched, True), daemon=True).start()
        threading.Thread(target=self._pump, args=(unwatched, False), daemon=True).start()

    def _pump(self, stream: IO[str], watched: bool) -> None:
        for line in stream:
            if watched:
                self.lines.put((time.monotonic(), line.rstrip("\n")))
            else:
                self.other.append(line)
        if watched:
            self.lines.put((time.monotonic(), None))  # end of output

    def wait_for(self, predicate: Callable[[str], bool], timeout: float) -> tuple[float, str]:
        """(monotonic time, line) of the first line matching; RuntimeError when the output ends or
        `timeout` s pass first."""
        deadline = time.monotonic() + timeout
        while not self.ended:
            try:
                at, line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise RuntimeError(f"no matching line within {timeout} s {self.state()}{self._peer()}") from None
            if line is None:
                self.ended = True
                break
            self.seen.append((at, line))
            if predicate(line):
                return at, line
        raise RuntimeError(f"output ended {self.state()}{self._peer()}")

    def state(self) -> str:
        """Its exit status (None while it runs: the output ends at exit, or just before it) and the
        last lines read of both its outputs."""
        self.catch_up()
        return f"(status {self.process.poll()}); seen: {self.seen[-5:]}; other: {self.other[-5:]}"

    def _peer(self) -> str:
        return "" if self.peer is None else f"; the other process {self.peer.state()}"

    def catch_up(self) -> list[tuple[float, str]]:
        """Take every output line read so far into `seen` (noting the end of output, after which a
        wait ends at once); returns those lines, (monotonic time, line)."""
        lines = []
        while True:
            try:
                at, line = self.lines.get_nowait()
            except queue.Empty:
                return lines
            if line is None:
                self.ended = True
            else:
                self.seen.append((at, line))
                lines.append((at, line))

    def finish(self, timeout: float) -> int:
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            raise

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


@dataclass
class Pair:
    """An emulator and a run on one config."""

    config: Path
    emulator: Child
    run: Child
    info: dict = field(default_factory=dict)

    def stop(self) -> None:
        self.run.stop()
        self.emulator.stop()

    def log(self) -> list[dict]:
        logs = sorted((self.config.parent / "logs").glob("robot-*.jsonl"))
        return read_log(logs[-1]) if logs else []


def start_pair(config: Path, inject: tuple[str, ...] = (), timeout: float = HANG, world: str = "quasi-static") -> Pair:
    """Start the emulator (in `world`), wait for its --info file (written when its ports are ready),
    then the run."""
    info = config.parent / "emulate-info.json"
    args = [*CLI, "emulate", "--config", str(config), "--info", str(info), "--actuator-speed", str(SPEED),
            "--world", world]  # fmt: skip
    for text in inject:
        args += ["--inject", text]
    emulator = Child(args, "stdout")
    try:
        emulator.wait_for(lambda line: line.startswith("emulate: ready"), timeout)
        run = Child([*CLI, "run", "--config", str(config)], "stderr")
    except BaseException:
        emulator.stop()
        raise
    emulator.peer, run.peer = run, emulator
    return Pair(config, emulator, run, json.loads(info.read_text(encoding="utf-8")))


def summary_of(pair: Pair, timeout: float) -> dict:
    """The run's JSON summary once it has exited (its status as `status`)."""
    status = pair.run.finish(timeout)
    out = "".join(pair.run.other)
    summary = json.loads(out[out.index("{"):]) if "{" in out else {}
    return {**summary, "status": status}


def hal_faults(events: list[dict], name: str) -> list[dict]:
    return [e for e in events if e["event"] == "fault" and e.get("source") == "hal" and e["name"] == name]


def nominal(folder: Path, robot: str, bus: str, steps: int = 5, timeout: float = HANG) -> dict:
    pair = start_pair(scenario_config(robot, bus, folder, steps))
    try:
        summary = summary_of(pair, timeout)
    finally:
        pair.stop()
    return {"scenario": f"nominal {robot} {bus}", "steps": summary.get("steps_completed"),
            "status": summary["status"], "outcome": summary.get("outcome"), "loop": summary.get("loop"),
            "faults": summary.get("hal_faults_raised")}  # fmt: skip


def landing_latencies(run_lines: list[tuple[float, str]], emulator_lines: list[tuple[float, str]]) -> list[float]:
    """s from the world's robot coming to rest on a face (the emulator's `landed on [..] at rest
    since .. (monotonic T)` lines) to the run's `step N: landed on KIND [..]` line for that face,
    each world landing matched once, to the nearest in time."""
    rests = []
    for _, line in emulator_lines:
        if "landed on [" in line and "(monotonic " in line:
            face = line[line.index("["):line.index("]") + 1]
            rests.append((face, float(line[line.index("(monotonic ") + 11:].rstrip(")"))))
    latencies = []
    for at, line in run_lines:
        if ": landed on " not in line or "[" not in line:
            continue
        face = line[line.index("["):line.index("]") + 1]
        candidates = [k for k, (other, _) in enumerate(rests) if other == face]
        if candidates:
            k = min(candidates, key=lambda c: abs(at - rests[c][1]))
            latencies.append(round(at - rests.pop(k)[1], 3))
    return latencies


def dynamic(folder: Path, robot: str, bus: str, steps: int = 4, timeout: float = HANG) -> dict:
    """`emulate --world dynamic` (MuJoCo in real time) and `run` beside it: steps, and the landing
    latency — from the world's robot at rest on a face to the run's landing line."""
    pair = start_pair(scenario_config(robot, bus, folder, steps), world="dynamic")
    try:
        summary = summary_of(pair, timeout)
    finally:
        pair.stop()
    latencies = landing_latencies(pair.run.catch_up(), pair.emulator.catch_up())
    return {"scenario": f"dynamic world {robot} {bus}", "steps": summary.get("steps_completed"),
            "failed_steps": summary.get("failed_steps"), "unplanned_landings": summary.get("unplanned_landings"),
            "status": summary["status"], "outcome": summary.get("outcome"), "loop": summary.get("loop"),
            "landing_latency_s": latencies, "faults": summary.get("hal_faults_raised")}  # fmt: skip


def killed(folder: Path, robot: str, bus: str, timeout: float = HANG) -> dict:
    """SIGKILL the emulator after the first landing: the run must end in a named fault (on CAN the
    boards just fall silent: it gives up after `fault_give_up`, 5 s here). `fault` is the fatal
    fault that ended the run when there is one (a pty answers EIO: LINK_LOST), else the first
    fault raised after the kill; a stall of the loaded machine may raise STALE_FEEDBACK first."""
    pair = start_pair(scenario_config(robot, bus, folder, 10, fault_give_up=5.0))
    try:
        pair.run.wait_for(lambda line: "step 1: landed" in line, timeout)
        pair.emulator.process.kill()
        killed_at = time.monotonic()
        fault_at, line = pair.run.wait_for(lambda text: text.startswith("run: fault") and "raised" in text, timeout)
        summary = summary_of(pair, timeout)
        exited_at = time.monotonic()
    finally:
        pair.stop()
    outcome = summary.get("outcome") or ""
    fatal = outcome.removeprefix("fault: ") if outcome.startswith("fault: ") else line.split()[2]
    return {"scenario": f"emulator killed {robot} {bus}", "fault": fatal, "first_raised": line.split()[2],
            "status": summary["status"],
            "outcome": summary.get("outcome"), "fault_after_s": round(fault_at - killed_at, 3),
            "exit_after_s": round(exited_at - killed_at, 3),
            "traceback": "Traceback" in "".join(pair.run.other)}  # fmt: skip


def terminated(folder: Path, robot: str, bus: str, timeout: float = HANG) -> dict:
    """SIGTERM the run once it is ready: it ends at the next tick with its summary."""
    pair = start_pair(scenario_config(robot, bus, folder, 10))
    try:
        pair.run.wait_for(lambda line: line.startswith("run: ready"), timeout)
        pair.run.process.send_signal(signal.SIGTERM)
        signalled_at = time.monotonic()
        summary = summary_of(pair, timeout)
        exited_at = time.monotonic()
    finally:
        pair.stop()
    return {"scenario": f"run terminated {robot} {bus}", "status": summary["status"], "outcome": summary.get("outcome"),
            "exit_after_s": round(exited_at - signalled_at, 3), "traceback": "Traceback" in "".join(pair.run.other)}


def stalled(folder: Path, robot: str, bus: str, seconds: float = 1.0, timeout: float = HANG) -> dict:
    """SIGSTOP the emulator for `seconds` after the first landing, then SIGCONT: STALE_FEEDBACK,
    hold, recovery, no false jam or break. `stale_after_s` is None when STALE_FEEDBACK was already
    raised at the stop (a stall of the loaded machine)."""
    pair = start_pair(scenario_config(robot, bus, folder, 2))
    try:
        pair.run.wait_for(lambda line: "step 1: landed" in line, timeout)
        os.kill(pair.emulator.process.pid, signal.SIGSTOP)
        stopped_at = time.monotonic()
        pair.run.catch_up()  # every line read before the stop, not only those a wait took
        stale = [line for _, line in pair.run.seen if "fault STALE_FEEDBACK " in line]
        if not stale or "STALE_FEEDBACK raised" not in stale[-1]:  # not still raised by a stall of the loaded machine
            pair.run.wait_for(lambda line: "STALE_FEEDBACK raised" in line, timeout)
        time.sleep(max(0.0, stopped_at + seconds - time.monotonic()))  # the stall itself, not a synchronisation
        os.kill(pair.emulator.process.pid, signal.SIGCONT)
        summary = summary_of(pair, timeout)
    finally:
        pair.stop()
    events = pair.log()
    stale = hal_faults(events, "STALE_FEEDBACK")
    before = [e for e in stale if e["at"] < stopped_at]
    already = bool(before) and before[-1]["change"] == "raised"  # a stall of the loaded machine raised it
    raised = [e["at"] - stopped_at for e in stale if e["change"] == "raised" and e["at"] >= stopped_at]
    false = [e for e in events if e["event"] == "fault" and e["name"] in ("JAM", "CABLE_BREAK")]
    return {"scenario": f"emulator stopped {seconds:g} s {robot} {bus}",
            "stale_in_stall": already or bool(raised),
            "stale_after_s": None if already or not raised else round(raised[0], 3),
            "holds_in_fault": summary.get("holds_in_fault"),
            "false_jam_or_break": len(false), "steps": summary.get("steps_completed"), "status": summary["status"],
            "outcome": summary.get("outcome")}  # fmt: skip


def cable_break(folder: Path, robot: str, bus: str, cable: str, timeout: float = HANG) -> dict:
    """Break `cable` in the emulator after the first landing: detected, recomputed, steps go on."""
    pair = start_pair(scenario_config(robot, bus, folder, 3), inject=(f"cable_break:{cable}@1",))
    try:
        # the run's line first: if the run ends without it, its output ends and this fails at once
        detected_at, _ = pair.run.wait_for(lambda line: "failure cable_break" in line, timeout)
        injected_at, _ = pair.emulator.wait_for(lambda line: "injected cable_break" in line, timeout)  # queued
        summary = summary_of(pair, timeout)
    finally:
        pair.stop()
    events = pair.log()
    return {"scenario": f"cable {cable} broken {robot} {bus}", "detected_after_s": round(detected_at - injected_at, 3),
            "broken": summary.get("broken"), "recomputes": len([e for e in events if e["event"] == "recompute"]),
            "steps": summary.get("steps_completed"), "status": summary["status"], "outcome": summary.get("outcome"),
            "loop": summary.get("loop")}  # fmt: skip


def injected(folder: Path, robot: str, bus: str, injection: str, timeout: float = HANG) -> dict:
    """A device fault injected in the emulator (`--inject`, e.g. stop_reading@1): how the run ends."""
    pair = start_pair(scenario_config(robot, bus, folder, 4), inject=(injection,))
    try:
        summary = summary_of(pair, timeout)
    finally:
        pair.stop()
    return {"scenario": f"injected {injection} {robot} {bus}", "status": summary["status"],
            "outcome": summary.get("outcome"), "steps": summary.get("steps_completed"),
            "faults": sorted(set(summary.get("hal_faults_raised", []))),
            "traceback": "Traceback" in "".join(pair.run.other)}  # fmt: skip


PROG = "python -m tensegrity_roll.tools.robot_path"


@one_line_errors(PROG)
def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--folder", default="runs/robot-path", help="work folder (configs, logs)")
    parser.add_argument("--only", action="append", metavar="SCENARIO",
                        help="run only these scenarios (nominal, killed, stalled, terminated, cable_break, injected, "
                             "dynamic)")
    args = parser.parse_args(argv)
    root = Path(args.folder)
    scenarios = [(nominal, robot, bus) for robot in ("six-rod", "twelve-rod") for bus in ("serial", "can")]
    scenarios += [(killed, "six-rod", bus) for bus in ("serial", "can")]
    scenarios += [(stalled, "six-rod", bus) for bus in ("serial", "can")]
    scenarios += [(terminated, "six-rod", "serial")]
    scenarios += [(cable_break, "six-rod", bus, "0-4") for bus in ("serial", "can")]
    scenarios += [(injected, "six-rod", "serial", text) for text in ("stop_reading@1", "silence:1.0@1", "exit@1")]
    scenarios += [(dynamic, "six-rod", "serial")]
    unknown = sorted(set(args.only or ()) - {s[0].__name__ for s in scenarios})
    if unknown:
        parser.error(f"--only: no scenario named {', '.join(unknown)} (there are nominal, killed, stalled, "
                     "terminated, cable_break, injected, dynamic)")
    scenarios = [s for s in scenarios if not args.only or s[0].__name__ in args.only]
    results = []
    for k, (scenario, *rest) in enumerate(scenarios):
        folder = root / f"{k:02d}-{scenario.__name__}"
        folder.mkdir(parents=True, exist_ok=True)
        results.append(scenario(folder, *rest))
        if not args.json:
            print(json.dumps(results[-1]), flush=True)
    if args.json:
        print(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
