"""`tensegrity benchmark [--json] [--repeat N]`: the package's speed figures, each with its target.

Each figure is the median of `repeat` runs (after one warm-up), printed with the machine and its
load average. Beside the relaxation figures stands the same method written plainly
(`tools.reference_relax`: numpy whole-array steps, and per-element Python loops), run interleaved
with the solver so that the ratios (`*_over_numpy`) saw the same load (the search and robust
recompute figures likewise, against the six-rod numpy reference: `against_numpy_reference`); `*_cpu_ms` figures are the
benchmark process's CPU time for the same runs, the figure to read on a shared machine. The
generated 30- and 60-rod spheres (`tools.robotgen.sphere`) run at batches of 1, 24, 100 and 1000.
Subprocess figures (import times, `tensegrity --help`, resident memory of the default bench run)
are measured in fresh processes, with compiled bytecode as an installed package has it: where the
environment sets PYTHONDONTWRITEBYTECODE, those processes write and read it under a temporary
PYTHONPYCACHEPREFIX instead (after one warm-up run); `import_environment_s` is `import_s` in the
environment as it is (with PYTHONDONTWRITEBYTECODE set: the package compiled from source in every
process).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.tools.tool_main import one_line_errors

if TYPE_CHECKING:  # numpy is imported where it is used: `tensegrity benchmark --help` stays light
    import numpy as np

ROOT = Path(__file__).resolve().parent.parent

TARGETS = {  # figure: (limit, unit, which issue asks)
    "relax_single_ms": (2.0, "ms", "#2"),
    "relax_single_over_numpy": (0.2, "x", "#16"),
    "relax_batch_over_numpy": (0.03, "x per shape", "#16"),
    "twelve_relax_single_over_numpy": (0.2, "x", "#16 (in proportion)"),
    "twelve_relax_batch_over_numpy": (0.03, "x per shape", "#16 (in proportion)"),
    "relax_single_over_numpy_cpu": (0.2, "x", "#16 (CPU time)"),
    "relax_batch_over_numpy_cpu": (0.03, "x per shape", "#16 (CPU time)"),
    "twelve_relax_single_over_numpy_cpu": (0.2, "x", "#16 (CPU time)"),
    "twelve_relax_batch_over_numpy_cpu": (0.03, "x per shape", "#16 (CPU time)"),
    "sphere60_relax_single_ms": (8.0, "ms", "#16"),
    "sphere60_relax_single_cpu_ms": (8.0, "ms", "#16 (CPU time)"),
    # issue 16's 8 ms over its machine's plain numpy DR of one six-rod shape, 4.5 ms (as greedy_co_over_numpy)
    "sphere60_relax_single_over_six_numpy": (8.0 / 4.5, "x", "#16 (8 ms / 4.5 ms there)"),
    "sphere30_batch1000_over_batch100": (1.0, "x", "#16 (per shape, CPU time)"),
    "sphere60_batch1000_over_batch100": (1.0, "x", "#16 (per shape, CPU time)"),
    "help_s": (0.12, "s", "#16"),
    "relax_batch_ms_per_shape": (0.3, "ms", "#2"),
    "twelve_relax_single_ms": (6.0, "ms", "#2 (3x six-rod)"),
    "twelve_relax_batch_ms_per_shape": (0.9, "ms", "#2 (3x six-rod)"),
    "import_s": (0.3, "s", "#2"),
    "greedy_co_ms": (12.0, "ms", "#16 (#3: 50)"),
    "greedy_co_cpu_ms": (12.0, "ms", "#16 (CPU time)"),
    # issue 16's 12 ms over its machine's plain numpy DR, 4.5 ms (the same reference, CPU time here)
    "greedy_co_over_numpy": (12.0 / 4.5, "x", "#16 (12 ms / 4.5 ms there)"),
    "greedy_pd_ms": (200.0, "ms", "#3"),
    "greedy_dp_ms": (200.0, "ms", "#3"),
    "mgmc_co_s": (10.0, "s", "#3 (2 workers)"),
    "recompute_ms": (100.0, "ms", "#4"),
    "twelve_recompute_ms": (400.0, "ms", "#4"),
    "decoder_frames_per_s": (20_000.0, "frames/s (min)", "#5"),
    "hal_cycle_ms": (2.0, "ms", "#5"),
    "can_missed_cycles_50hz": (0.0, "cycles", "#5"),
    "tick_ms": (1.0, "ms", "#6"),
    "bench_wall_s": (10.0, "s", "#6"),
    "rss_mb": (52.0, "MB", "#16 (#7: 60)"),
    "reference_over_single": (3.0, "x (min)", "#7"),
    "reference_over_batch": (20.0, "x (min)", "#7"),
    "atlas_lookup_ms": (1.0, "ms", "#8"),
    "robust_recompute_ms": (200.0, "ms", "#13"),
    "twelve_robust_recompute_ms": (800.0, "ms", "#13"),
    "dynamic_twelve_realtime_x": (5.0, "x (min)", "#12"),
    "dynamic_landing_latency_s": (0.3, "s (simulated)", "#13"),
    "robustness_library_s": (300.0, "s", "#12 (2 workers)"),
}
MINIMUMS = {"decoder_frames_per_s", "reference_over_single", "reference_over_batch", "dynamic_twelve_realtime_x"}


def median_time(work: Callable[[], object], repeat: int) -> float:
    work()
    times = []
    for _ in range(repeat):
        began = time.perf_counter()
        work()
        times.append(time.perf_counter() - began)
    return statistics.median(times)


def interleaved_medians(works: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Median seconds of each work, run in turn (one warm-up each, then `repeat` rounds of all), so
    that every figure whose ratio is taken saw the same load on a shared machine. Beside each
    wall-clock median, "NAME cpu" is the median CPU time of this process (BLAS pinned to one
    thread), the figure to read when other processes share the cores."""
    times: dict[str, list[float]] = {name: [] for name in works}
    cpu: dict[str, list[float]] = {name: [] for name in works}
    for round_ in range(repeat + 1):
        for name, work in works.items():
            began, began_cpu = time.perf_counter(), time.process_time()
            work()
            if round_:
                times[name].append(time.perf_counter() - began)
                cpu[name].append(time.process_time() - began_cpu)
    return {**{name: statistics.median(values) for name, values in times.items()},
            **{f"{name} cpu": statistics.median(values) for name, values in cpu.items()}}  # fmt: skip


def _deformed(structure, count: int, seed: int = 0) -> np.ndarray:
    import numpy as np

    rng = np.random.default_rng(seed)
    lengths = np.tile(structure.d_neutral, (count, 1))
    for row in lengths:
        chosen = rng.choice(structure.n_cables, 4, replace=False)
        row[chosen] = structure.d_min[chosen] if structure.d_neutral[0] == structure.d_max[0] else \
            rng.choice([structure.d_min[0], structure.d_max[0]], 4)  # fmt: skip
    return lengths


def relaxation_figures(repeat: int) -> dict:
    """Six- and twelve-rod: single and batch-of-24 relaxations beside the plain numpy and the plain
    Python reference (`tools.reference_relax`) of the same method, all in this run; the cost of a
    call that does no iteration."""
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax
    from tensegrity_roll.tools.reference_relax import numpy_reference_relax, reference_relax

    figures = {}
    for prefix, name in (("", "six-rod"), ("twelve_", "twelve-rod")):
        structure = load_robot(name)
        neutral = relax(structure).positions[0]
        batch = _deformed(structure, 24)
        single = batch[0]
        plain_d, plain_x = single.tolist(), neutral.tolist()
        seconds = interleaved_medians({
            "single": lambda s=structure, d=single, x=neutral: relax(s, d, start=x),
            "batch": lambda s=structure, d=batch, x=neutral: relax(s, d, start=x),
            "numpy": lambda s=structure, d=single, x=neutral: numpy_reference_relax(s, d, x),
            "python": lambda s=structure, d=plain_d, x=plain_x: reference_relax(s, d, x)}, repeat)  # fmt: skip
        figures[f"{prefix}relax_single_ms"] = 1e3 * seconds["single"]
        figures[f"{prefix}relax_batch_ms_per_shape"] = 1e3 / 24 * seconds["batch"]
        figures[f"{prefix}relax_iterations_mean"] = float(relax(structure, batch, start=neutral).iterations.mean())
        figures[f"{prefix}reference_single_ms"] = 1e3 * seconds["python"]
        figures[f"{prefix}numpy_reference_single_ms"] = 1e3 * seconds["numpy"]
        figures[f"{prefix}relax_single_over_numpy"] = seconds["single"] / seconds["numpy"]
        figures[f"{prefix}relax_batch_over_numpy"] = seconds["batch"] / 24 / seconds["numpy"]
        figures[f"{prefix}relax_single_cpu_ms"] = 1e3 * seconds["single cpu"]
        figures[f"{prefix}relax_batch_cpu_ms_per_shape"] = 1e3 / 24 * seconds["batch cpu"]
        figures[f"{prefix}relax_single_over_numpy_cpu"] = seconds["single cpu"] / seconds["numpy cpu"]
        figures[f"{prefix}relax_batch_over_numpy_cpu"] = seconds["batch cpu"] / 24 / seconds["numpy cpu"]
    six = load_robot("six-rod")
    at_rest = relax(six).positions[0]
    figures["relax_call_overhead_ms"] = 1e3 * median_time(
        lambda: relax(six, start=at_rest, settings=RelaxSettings(tol=1e3)), repeat)  # fmt: skip
    figures["reference_over_single"] = figures["reference_single_ms"] / figures["relax_single_ms"]
    figures["reference_over_batch"] = figures["reference_single_ms"] / figures["relax_batch_ms_per_shape"]
    return figures


def sphere_figures(repeat: int) -> dict:
    """Generated spheres of 30 and 60 rods (`tools.robotgen.sphere`): ms per shape for batches of
    1, 24, 100 and 1000 random actuations (six cables each, uniform in range) from the neutral
    shape, the plain numpy reference on one shape, and batch 1000 per shape over batch 100 per
    shape on the same 1000 shapes (ten batches of 100, `..._batch100x10_...`: the first 100 alone
    need more iterations per shape than the 1000, which made the ratio read the shapes, not the
    batch size), median of three rounds. The single shape also runs beside the six-rod numpy
    reference of `relax_single_over_numpy` (`..._over_six_numpy`, CPU time): the yardstick issue 16's
    absolute targets were set against (4.5 ms on its machine)."""
    import numpy as np
    from tensegrity_roll.onboard.model.structure import structure_from_dict
    from tensegrity_roll.onboard.physics.relax import relax
    from tensegrity_roll.tools.reference_relax import numpy_reference_relax
    from tensegrity_roll.tools.robotgen import sphere

    six_reference = six_numpy_reference()
    figures = {}
    for rods in (30, 60):
        structure = structure_from_dict(sphere(rods))
        neutral = relax(structure).positions[0]
        rng = np.random.default_rng(rods)
        lengths = np.tile(structure.d_neutral, (1000, 1))
        for row in lengths:
            chosen = rng.choice(structure.n_cables, 6, replace=False)
            row[chosen] = rng.uniform(structure.d_min[chosen], structure.d_max[chosen])
        prefix = f"sphere{rods}_"
        seconds = interleaved_medians({
            "single": lambda s=structure, d=lengths[0], x=neutral: relax(s, d, start=x),
            "numpy": lambda s=structure, d=lengths[0], x=neutral: numpy_reference_relax(s, d, x),
            "six numpy": six_reference}, max(1, repeat // 3))  # fmt: skip
        figures[f"{prefix}relax_single_ms"] = 1e3 * seconds["single"]
        figures[f"{prefix}numpy_reference_single_ms"] = 1e3 * seconds["numpy"]
        figures[f"{prefix}relax_single_over_numpy"] = seconds["single"] / seconds["numpy"]
        figures[f"{prefix}relax_single_cpu_ms"] = 1e3 * seconds["single cpu"]
        figures[f"{prefix}relax_single_over_numpy_cpu"] = seconds["single cpu"] / seconds["numpy cpu"]
        figures[f"{prefix}relax_single_over_six_numpy"] = seconds["single cpu"] / seconds["six numpy cpu"]
        works = {f"batch{size}": lambda s=structure, d=lengths[:size], x=neutral: relax(s, d, start=x)
                 for size in (24, 100, 1000)}  # fmt: skip
        works["batch100x10"] = lambda s=structure, d=lengths, x=neutral: [relax(s, d[k : k + 100], start=x)
                                                                          for k in range(0, 1000, 100)]  # fmt: skip
        batches = interleaved_medians(works, 3)
        for size in (24, 100, 1000):
            figures[f"{prefix}relax_batch{size}_ms_per_shape"] = 1e3 / size * batches[f"batch{size}"]
            figures[f"{prefix}relax_batch{size}_cpu_ms_per_shape"] = 1e3 / size * batches[f"batch{size} cpu"]
        figures[f"{prefix}relax_batch100x10_cpu_ms_per_shape"] = batches["batch100x10 cpu"]  # 1e3 ms / 1000 shapes
        result = relax(structure, lengths[:100], start=neutral)
        figures[f"{prefix}converged_of_100"] = float(np.sum(result.converged))
        figures[f"{prefix}batch1000_over_batch100"] = batches["batch1000 cpu"] / batches["batch100x10 cpu"]
    return figures


def six_numpy_reference() -> Callable[[], object]:
    """The yardstick of every `*_over_numpy` figure: the plain numpy reference (`tools.reference_relax`)
    relaxing the six-rod's first benchmark actuation from its neutral shape, the case of
    `relax_single_over_numpy`."""
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics.relax import relax
    from tensegrity_roll.tools.reference_relax import numpy_reference_relax

    six = load_robot("six-rod")
    single, neutral = _deformed(six, 24)[0], relax(six).positions[0]
    return lambda: numpy_reference_relax(six, single, neutral)


def against_numpy_reference(works: dict[str, Callable[[], object]], repeat: int, group: str) -> dict:
    """Figures of the works (name -> callable) run interleaved with the plain numpy reference of
    one six-rod relaxation (`tools.reference_relax`, the case of `relax_single_over_numpy`):
    NAME_ms (wall) and NAME_cpu_ms, NAME_over_numpy (CPU time ÷ the reference's CPU time in the
    same rounds: the figure that travels between machines and loads), and the reference itself
    as GROUP_numpy_reference_cpu_ms."""
    seconds = interleaved_medians({**works, "reference": six_numpy_reference()}, repeat)
    figures = {f"{group}_numpy_reference_cpu_ms": 1e3 * seconds["reference cpu"]}
    for name in works:
        figures.update({f"{name}_ms": 1e3 * seconds[name], f"{name}_cpu_ms": 1e3 * seconds[f"{name} cpu"],
                        f"{name}_over_numpy": seconds[f"{name} cpu"] / seconds["reference cpu"]})  # fmt: skip
    return figures


def search_figures(repeat: int) -> dict:
    """The greedy searches and the onboard recompute (`against_numpy_reference`), then MGMC."""
    from concurrent.futures import ProcessPoolExecutor

    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
    from tensegrity_roll.onboard.search.recompute import recompute
    from tensegrity_roll.tools.mgmc import MgmcSettings, mgmc

    six, twelve = load_robot("six-rod"), load_robot("twelve-rod")
    co = stability.step_choice(six, "CO")
    pd, dp = stability.step_choice(twelve, "PD"), stability.step_choice(twelve, "DP")
    symmetric = GreedySettings(symmetric=True)
    face = stability.face_index(six, [0, 4, 8])
    perpendicular = stability.face_index(twelve, [1, 3, 5, 7])
    figures = against_numpy_reference({
        "greedy_co": lambda: greedy_search(six, co),
        "greedy_pd": lambda: greedy_search(twelve, pd, symmetric, mirror=twelve.mirror),
        "greedy_dp": lambda: greedy_search(twelve, dp, symmetric, mirror=twelve.mirror),
        "recompute": lambda: recompute(six, None, base=face, edge=(0, 4), broken=[six.cable_index(0, 8)]),
        "twelve_recompute": lambda: recompute(twelve, None, base=perpendicular, edge=(1, 7),
                                              broken=[twelve.cable_index(0, 2)])}, repeat, "search")  # fmt: skip
    with ProcessPoolExecutor(2) as pool:
        settings = MgmcSettings(generations=30, samples=500, delta=0.01, seed=0)
        figures["mgmc_co_s"] = median_time(lambda: mgmc(six, stability.step_choice(six, "CO"), settings,
                                                        executor=pool, workers=2, progress=None), 1)  # fmt: skip
    figures["mgmc_co_one_worker_s"] = median_time(lambda: mgmc(six, stability.step_choice(six, "CO"), settings,
                                                               progress=None), 1)  # fmt: skip
    return figures


def hal_figures(repeat: int) -> dict:
    from tensegrity_roll.hal.rig import make_rig
    from tensegrity_roll.hal.wire import can_protocol as cp
    from tensegrity_roll.hal.wire import serial_protocol as sp
    from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
    from tensegrity_roll.onboard.model.robot_files import load_robot

    frames = [cp.encode_feedback_length(k, 1, [0.1, 0.12, 0.14]) for k in range(2000)]
    decode = cp.decode_feedback
    seconds = median_time(lambda: [decode(cp.FEEDBACK_LENGTH, f) for f in frames], repeat)
    serial_stream = b"".join(sp.encode_frame(sp.encode_feedback(k, 1, [0.1] * 48, [0.5] * 48)) for k in range(500))
    serial_seconds = median_time(lambda: sp.FrameDecoder().feed(serial_stream), repeat)
    twelve = load_robot("twelve-rod")
    rig = make_rig("can-virtual", SimulatedRobot(twelve))
    missed, cycles, target = 0, [], twelve.d_neutral.copy()
    try:
        for _ in range(250):  # 5 s at 50 Hz: command and read all 48 spools each cycle
            began = time.perf_counter()
            rig.actuators.command(target)
            states = rig.actuators.read()
            cycles.append(time.perf_counter() - began)
            missed += any(s.age > 0.021 for s in states)
            rig.advance(0.02)
    finally:
        rig.close()
    return {"decoder_frames_per_s": len(frames) / seconds, "serial_frames_per_s": 500 / serial_seconds,
            "hal_cycle_ms": 1e3 * statistics.median(cycles), "can_missed_cycles_50hz": float(missed)}  # fmt: skip


def controller_figures(repeat: int) -> dict:
    import numpy as np
    from tensegrity_roll.onboard.app.bench import run_bench
    from tensegrity_roll.onboard.app.scene import load_scene

    result = run_bench(load_scene(), "sim", None, Path(os.environ.get("TMPDIR", "/tmp")) / "tensegrity-benchmark")
    ticks = _tick_times()
    return {"tick_ms": 1e3 * statistics.median(ticks), "tick_p99_ms": 1e3 * float(np.percentile(ticks, 99)),
            "bench_wall_s": result.seconds,
            "bench_steps_completed": float(result.summary["steps_completed"])}  # fmt: skip


def _tick_times() -> list[float]:
    """Filter + state machine + command per tick, on the simulated HAL at rest and deforming."""
    import tempfile

    from tensegrity_roll.hal.rig import make_rig
    from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
    from tensegrity_roll.onboard.autonomy.controller import Controller
    from tensegrity_roll.onboard.autonomy.runlog import RunLog
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.policies.library import load_shipped_library

    structure = load_robot("six-rod")
    robot = SimulatedRobot(structure)
    rig = make_rig("sim", robot)
    with tempfile.TemporaryDirectory() as folder:
        controller = Controller(structure, load_shipped_library(structure), rig.actuators, rig.imu,
                                RunLog(Path(folder) / "log.jsonl", sync=False), robot.base)  # fmt: skip
        times = []
        for _ in range(300):
            rig.advance(0.02)
            began = time.perf_counter()
            controller.tick(robot.time)
            times.append(time.perf_counter() - began)
        controller.log.close()
    rig.close()
    return times


def _fresh_seconds(code: str, runs: int = 5, env: dict[str, str] | None = None) -> float:
    """Median seconds that `code` prints (a perf_counter difference), each run in a fresh process
    (after one warm-up run, which writes the bytecode where `env` lets it)."""
    times = []
    for _ in range(runs + 1):
        out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                             env=env)  # fmt: skip
        times.append(float(out.stdout))
    return statistics.median(times[1:])


def _bytecode_environment(folder: str) -> dict[str, str]:
    """The environment with bytecode written and read (under `folder` when the environment forbids
    writing it beside the sources)."""
    env = dict(os.environ)
    if env.pop("PYTHONDONTWRITEBYTECODE", None):
        env["PYTHONPYCACHEPREFIX"] = folder
    return env


def process_figures() -> dict:
    """Fresh processes: import times of the onboard entry points, `tensegrity --help`, and the
    resident memory of the default bench run (bytecode: the module docstring)."""
    import tempfile

    imports = {"import_s": "tensegrity_roll.onboard.physics.relax, tensegrity_roll.onboard.search.greedy",
               "import_relax_s": "tensegrity_roll.onboard.physics.relax",
               "import_greedy_s": "tensegrity_roll.onboard.search.greedy",
               "import_cli_s": "tensegrity_roll.onboard.app.cli"}  # fmt: skip
    timed = "import time; t = time.perf_counter(); import {}; print(time.perf_counter() - t)"
    script = Path(sys.executable).with_name("tensegrity")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "tensegrity_roll.onboard"]
    with tempfile.TemporaryDirectory() as folder:
        env = _bytecode_environment(folder)
        figures = {name: _fresh_seconds(timed.format(modules), env=env) for name, modules in imports.items()}
        figures["help_s"] = median_time(lambda: subprocess.run([*command, "--help"], capture_output=True, check=True,
                                                               env=env), 5)  # fmt: skip
    figures["import_environment_s"] = _fresh_seconds(timed.format(imports["import_s"]))
    # a fresh parent whose only child is the bench run, so no earlier child's peak counts
    folder = str(Path(os.environ.get("TMPDIR", "/tmp")) / "tensegrity-benchmark")
    probe = ("import resource, subprocess, sys; "
             "subprocess.run([sys.executable, '-m', 'tensegrity_roll.onboard', 'bench', "
             f"'--no-plot', '--json', '--out', {folder!r}], capture_output=True, check=True); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True)
    figures["rss_mb"] = float(out.stdout) / 1024.0
    return figures


def atlas_figures(repeat: int) -> dict:
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.policies.library import failure_key, load_shipped_library

    six = load_robot("six-rod")
    library = load_shipped_library(six)
    face = stability.face_index(six, [0, 4, 8])
    key = failure_key()
    seconds = median_time(lambda: [library.find("CO", face, (0, 4), key) for _ in range(1000)], repeat)
    return {"atlas_lookup_ms": seconds}  # 1000 lookups: ms per lookup


def atlas_build_figures() -> dict:
    """The six-rod single-failure atlas, every step type, on 2 and on 1 local worker."""
    import tempfile

    from tensegrity_roll.tools.atlas import AtlasSettings, build_atlas

    settings = AtlasSettings(pairs="none")
    figures = {}
    for workers in (2, 1):
        with tempfile.TemporaryDirectory() as folder:
            summary = build_atlas("six-rod", Path(folder), settings, workers=workers, progress=False)
        figures[f"atlas_six_single_{workers}w_s"] = summary.seconds
    figures["atlas_cases_distinct"] = float(summary.distinct)
    figures["atlas_speedup_2w"] = figures["atlas_six_single_1w_s"] / figures["atlas_six_single_2w_s"]
    return figures


def robust_figures(repeat: int) -> dict:
    """The onboard recompute with the robust objective (the controller's setting), the cases of
    `recompute_ms` and `twelve_recompute_ms`."""
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.onboard.physics import stability
    from tensegrity_roll.onboard.physics.robust import ModelError
    from tensegrity_roll.onboard.search.recompute import recompute

    six, twelve = load_robot("six-rod"), load_robot("twelve-rod")
    error = ModelError()
    face = stability.face_index(six, [0, 4, 8])
    perpendicular = stability.face_index(twelve, [1, 3, 5, 7])
    return against_numpy_reference({
        "robust_recompute": lambda: recompute(six, None, base=face, edge=(0, 4), broken=[six.cable_index(0, 8)],
                                              robust=error),
        "twelve_robust_recompute": lambda: recompute(twelve, None, base=perpendicular, edge=(1, 7),
                                                     broken=[twelve.cable_index(0, 2)], robust=error),
    }, repeat, "robust")  # fmt: skip


def dynamic_figures(repeat: int) -> dict:
    """Real-time factor of the dynamic world, each robot executing its first shipped policy for 6 s
    (ramp, tip, landing) after construction: simulated s per CPU s of this process (`_realtime_x`,
    what an idle machine gives as wall time; the machine is shared) and per wall s (`_wall_x`)."""
    from tensegrity_roll.hal.world.dynamic import DynamicRobot
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.policies.library import load_shipped_library

    figures = {}
    for name, key in (("six-rod", "dynamic_six_realtime_x"), ("twelve-rod", "dynamic_twelve_realtime_x")):
        structure = load_robot(name)
        policy = load_shipped_library(structure).policies[0]

        def step(structure=structure, policy=policy) -> None:
            world = DynamicRobot(structure, policy.base)
            world.set_targets(dict(enumerate(policy.lengths)))
            world.advance(6.0)

        began = time.process_time()
        figures[key.replace("_x", "_wall_x")] = 6.0 / median_time(step, max(1, repeat // 5))
        figures[key] = 6.0 * (max(1, repeat // 5) + 1) / (time.process_time() - began)
    figures["dynamic_landing_latency_s"] = dynamic_landing_latency()
    return figures


def dynamic_landing_latency(steps: int = 3) -> float:
    """s (simulated clock): the longest time from the dynamic world's robot coming to rest on a face
    to the controller recognising the landing, over a `steps`-step bench run of the default scene
    (the bench summary's `landing_latency`; deterministic)."""
    import tempfile
    from pathlib import Path

    from tensegrity_roll.onboard.app.bench import run_bench
    from tensegrity_roll.onboard.app.scene import load_scene

    with tempfile.TemporaryDirectory() as folder:
        latency = run_bench(load_scene(), "sim", steps, Path(folder), world="dynamic").summary["landing_latency"]
    if latency["max"] is None:
        raise RuntimeError("dynamic landing latency: the bench run recognised no landing the world made")
    return latency["max"]


def robustness_figures() -> dict:
    """Wall time of `tensegrity robustness` over the six-rod and twelve-rod libraries (all 15 shipped
    policies), 20 trials each, on 2 local workers."""
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.tools.robustness import robustness, select

    seconds = 0.0
    for name in ("six-rod", "twelve-rod"):
        structure = load_robot(name)
        policies, indices = select(structure, None, [])
        seconds += robustness(structure, policies, indices, 20, workers=2, progress=False)[2]
    return {"robustness_library_s": seconds}


def _processor() -> str:
    """The CPU's model name (/proc/cpuinfo on Linux, where `platform.processor()` is empty), else
    what `platform` knows."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    return platform.processor() or "processor unknown"


def machine() -> str:
    import numpy as np

    load = ", load average {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()) if hasattr(os, "getloadavg") else ""
    return (f"{platform.machine()}, {os.cpu_count()} cores, {_processor()}, "
            f"Python {platform.python_version()}, numpy {np.__version__}{load}")


def collect(repeat: int, parts: list[str], progress: Callable[[str], None] | None = None) -> dict:
    """Every figure of the groups `parts`; `progress(text)` hears of each group as it starts."""
    figures: dict[str, float] = {}
    steps = {"relax": lambda: relaxation_figures(repeat), "spheres": lambda: sphere_figures(repeat),
             "search": lambda: search_figures(max(3, repeat // 3)),
             "hal": lambda: hal_figures(repeat), "controller": lambda: controller_figures(repeat),
             "process": process_figures, "atlas": lambda: atlas_figures(repeat),
             "atlas-build": atlas_build_figures, "robust": lambda: robust_figures(max(3, repeat // 3)),
             "dynamic": lambda: dynamic_figures(repeat), "robustness": robustness_figures}  # fmt: skip
    for k, part in enumerate(parts, start=1):
        if progress:
            progress(f"benchmark: measuring {part} ({k}/{len(parts)})")
        figures.update(steps[part]())
    return figures


def verdicts(figures: dict) -> dict:
    out = {}
    for name, (limit, _, _) in TARGETS.items():
        if name in figures:
            out[name] = figures[name] >= limit if name in MINIMUMS else figures[name] <= limit
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print figures, targets and verdicts as JSON")
    parser.add_argument("--repeat", type=int, default=15, help="runs per figure (median)")
    parser.add_argument("--only", action="append",
                        choices=["relax", "spheres", "search", "hal", "controller", "process", "atlas",
                                 "atlas-build", "robust", "dynamic", "robustness"],
                        help="measure only these groups (repeatable; robustness, minutes long, only when named)")


def run(args: argparse.Namespace) -> int:
    parts = args.only or ["relax", "spheres", "search", "hal", "controller", "process", "atlas", "atlas-build",
                          "robust", "dynamic"]
    if args.repeat < 1:
        from tensegrity_roll.onboard.core.errors import TensegrityError

        raise TensegrityError(f"--repeat must be at least 1, got {args.repeat}")
    on_terminal = sys.stderr.isatty()  # progress for a person watching; logs and pipes stay clean
    figures = collect(args.repeat, parts, (lambda text: print(text, file=sys.stderr, flush=True)) if on_terminal
                      else None)  # fmt: skip
    met = verdicts(figures)
    if args.json:
        json.dump({"machine": machine(), "figures": figures, "targets": {k: v[0] for k, v in TARGETS.items()},
                   "met": met}, sys.stdout, indent=1)  # fmt: skip
        sys.stdout.write("\n")
        return 0
    print(f"machine: {machine()}")
    print(f"{'figure':34s} {'value':>12s}  {'target':>16s}  ok")
    for name, value in figures.items():
        limit = TARGETS.get(name)
        target = "" if limit is None else f"{'>=' if name in MINIMUMS else '<='} {limit[0]:g} {limit[1].split()[0]}"
        flag = "" if name not in met else ("yes" if met[name] else "NO")
        print(f"{name:34s} {value:12.4g}  {target:>16s}  {flag}")
    return 0


PROG = "python -m tensegrity_roll.tools.benchmark"


@one_line_errors(PROG)
def main() -> int:
    parser = OneLineParser(prog=PROG)
    add_arguments(parser)
    return run(parser.parse_args())


if __name__ == "__main__":
    raise SystemExit(main())
