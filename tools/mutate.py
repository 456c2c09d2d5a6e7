"""Mutation testing of the safety- and decision-critical functions: `python -m tensegrity_roll.tools.mutate`.

Each mutant changes one operator in one target function (a comparison, an arithmetic or boolean
operator, a constant, `min`↔`max`, an `if` whose body is skipped, a `raise` removed); the tests
named for its group then run in a fresh process that imports the mutated module (an import hook
serves the mutated code: no file is ever changed). A mutant the tests fail on is *killed*; one
they pass is a *survivor*: either a missing test or an equivalent change, to be read and judged.

    python -m tensegrity_roll.tools.mutate                 # every group, a summary per group
    python -m tensegrity_roll.tools.mutate --group limiter --group framing --json
    python -m tensegrity_roll.tools.mutate --list          # the mutants, without running tests

Standard library only. Exit status 0 when it ran (survivors are reported, not an error), 2 on a
bad argument.
"""

from __future__ import annotations

import argparse
import ast
import importlib.abc
import importlib.util
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from tensegrity_roll.onboard.app.one_line_parser import OneLineParser
from tensegrity_roll.tools.tool_main import one_line_errors

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "tensegrity_roll"

# group: (targets "module:Qualified.name", pytest arguments: the tests that exercise them) — the
# tests must be in-process (a child process the tests start would not see the mutant)
GROUPS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "limiter": (("hal.safety:quantise_inward", "hal.safety:CommandLimiter.limit", "hal.safety:CommandLimiter.checked",
                 "hal.safety:CommandLimiter._check_time", "hal.safety:CommandLimiter.reset"),
                ("tests/test_wire_safety.py", "tests/test_hal.py::test_targets_are_clamped_and_rate_limited")),
    "framing": (("hal.wire.serial_protocol:cobs_encode", "hal.wire.serial_protocol:cobs_decode",
                 "hal.wire.serial_protocol:encode_frame", "hal.wire.serial_protocol:FrameDecoder.feed",
                 "hal.wire.serial_protocol:FrameDecoder._close", "hal.wire.can_protocol:to_counts",
                 "hal.wire.can_protocol:saturated_count"),
                ("tests/test_wire_safety.py", "tests/test_protocols.py")),
    "stepper": (("onboard.autonomy.stepper:StepMachine.tick", "onboard.autonomy.stepper:StepMachine._guarded"),
                ("tests/test_decisions.py::test_simultaneous_inputs_follow_the_guard_order",
                 "tests/test_autonomy.py::test_transitions", "tests/test_autonomy.py::test_timeouts")),
    "detectors": (("onboard.autonomy.break_detector:CableBreakDetector.update",
                   "onboard.autonomy.break_detector:CableBreakDetector.clear"),
                  ("tests/test_decisions.py", "tests/test_autonomy.py::test_break_detector_debounces_masks_and_latches",
                   "-k", "detector")),
    "heuristic": (("onboard.physics.stability:centre_of_mass", "onboard.physics.stability:_projected",
                   "onboard.physics.stability:heuristic"),
                  ("tests/test_stability.py",
                   "tests/test_decisions.py::test_centre_of_mass_is_weighted_by_the_node_masses")),
    "greedy": (("onboard.search.greedy:_rigid_goal", "onboard.search.greedy:greedy_search"),
               ("tests/test_decisions.py", "tests/test_greedy_mgmc.py", "-k", "greedy")),
}  # fmt: skip

# Known bugs, seeded back (each once found by a fuzzer or a newcomer): each a text change of one module
# that its group's tests must fail on:
# name: (group, module, the text, its replacement)
SEEDED: dict[str, tuple[str, str, str, str]] = {
    "limiter without its lower clamp": ("limiter", "hal.safety",
        "value = min(max(wanted, self.d_min[cable]), self.d_max[cable])", "value = min(wanted, self.d_max[cable])"),
    "cobs_decode without its code < 255 check": ("framing", "hal.wire.serial_protocol",
        "if code < 255 and index < len(data):", "if index < len(data):"),
    "REST's step request before its tipping": ("stepper", "onboard.autonomy.stepper",
        '    Transition(State.REST, State.ROTATE, "tipping detected (unplanned)", lambda i: i.tipping),\n'
        '    Transition(State.REST, State.DEFORM, "step requested", lambda i: i.step_requested),\n',
        '    Transition(State.REST, State.DEFORM, "step requested", lambda i: i.step_requested),\n'
        '    Transition(State.REST, State.ROTATE, "tipping detected (unplanned)", lambda i: i.tipping),\n'),
    "break detector fraction 0.5": ("detectors", "onboard.autonomy.break_detector",
        "fraction: float = 0.25", "fraction: float = 0.5"),
    "centre of mass as a plain mean": ("heuristic", "onboard.physics.stability",
        "weights = structure.masses / structure.masses.sum()",
        "weights = np.full(structure.masses.size, 1.0 / structure.masses.size)"),
    "greedy accepting a mechanism goal": ("greedy", "onboard.search.greedy",
        '.status[0] == "converged"', '.status[0] in ("converged", "mechanism")'),
}  # fmt: skip

COMPARE_SWAPS = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
                 ast.NotEq: ast.Eq, ast.In: ast.NotIn, ast.NotIn: ast.In, ast.Is: ast.IsNot,
                 ast.IsNot: ast.Is}  # fmt: skip
BINARY_SWAPS = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.BitAnd: ast.BitOr,
                ast.BitOr: ast.BitAnd, ast.FloorDiv: ast.Mult, ast.Mod: ast.FloorDiv}  # fmt: skip
SYMBOLS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!=", ast.In: "in",
           ast.NotIn: "not in", ast.Is: "is", ast.IsNot: "is not", ast.Add: "+", ast.Sub: "-", ast.Mult: "*",
           ast.Div: "/", ast.BitAnd: "&", ast.BitOr: "|", ast.FloorDiv: "//", ast.Mod: "%", ast.And: "and",
           ast.Or: "or"}  # fmt: skip


@dataclass(frozen=True)
class Mutant:
    target: str  # module:Qualified.name
    index: int  # the index-th mutation site of the target, in ast.walk order
    line: int
    change: str


def _source_of(module: str) -> Path:
    spec = importlib.util.find_spec(f"{PACKAGE}.{module}")
    if spec is None or spec.origin is None:
        raise SystemExit(f"mutate: no module {PACKAGE}.{module}")
    return Path(spec.origin)


def _function(tree: ast.Module, qualname: str) -> ast.AST:
    node: ast.AST = tree
    for name in qualname.split("."):
        found = [n for n in ast.iter_child_nodes(node)
                 if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name == name]  # fmt: skip
        if not found:
            raise SystemExit(f"mutate: no {qualname} in the module")
        node = found[0]
    return node


def _sites(function: ast.AST) -> Iterator[tuple[ast.AST, int, str, Callable[[], None]]]:
    """(node, line, description, apply) for every mutation of `function`, in a fixed order."""
    slots = {id(child): (items, i) for node in ast.walk(function) for _, items in ast.iter_fields(node)
             if isinstance(items, list) for i, child in enumerate(items)}  # fmt: skip
    in_messages = {id(n) for text in ast.walk(function) if isinstance(text, ast.JoinedStr) for n in ast.walk(text)}
    annotations = [getattr(n, name) for n in ast.walk(function) for name in ("annotation", "returns")
                   if isinstance(getattr(n, name, None), ast.AST)]  # fmt: skip
    in_annotations = {id(n) for annotation in annotations for n in ast.walk(annotation)}
    for node in ast.walk(function):
        if id(node) in in_messages:  # an f-string's arithmetic only changes a message
            continue
        if id(node) in in_annotations:  # `X | None` in a hint: never evaluated (postponed annotations)
            continue
        line = getattr(node, "lineno", 0)
        if isinstance(node, ast.Compare):
            for i, op in enumerate(node.ops):
                if type(op) in COMPARE_SWAPS:
                    new = COMPARE_SWAPS[type(op)]
                    yield node, line, f"{SYMBOLS[type(op)]} → {SYMBOLS[new]}", _setter(node.ops, i, new())
        elif isinstance(node, (ast.BinOp, ast.AugAssign)) and type(node.op) in BINARY_SWAPS:
            new = BINARY_SWAPS[type(node.op)]
            yield node, line, f"{SYMBOLS[type(node.op)]} → {SYMBOLS[new]}", _attribute(node, "op", new())
        elif isinstance(node, ast.BoolOp):
            new = ast.Or if isinstance(node.op, ast.And) else ast.And
            yield node, line, f"{SYMBOLS[type(node.op)]} → {SYMBOLS[new]}", _attribute(node, "op", new())
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            yield node, line, "not x → x", _attribute(node, "op", ast.UAdd())
        elif isinstance(node, ast.Constant) and type(node.value) in (int, float) and not isinstance(node.value, bool):
            new_value = node.value + 1 if isinstance(node.value, int) else (node.value * 2 if node.value else 1.0)
            yield node, line, f"{node.value!r} → {new_value!r}", _attribute(node, "value", new_value)
        elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
            yield node, line, f"{node.value} → {not node.value}", _attribute(node, "value", not node.value)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("min", "max"):
            new_name = "max" if node.func.id == "min" else "min"
            yield node, line, f"{node.func.id} → {new_name}", _attribute(node.func, "id", new_name)
        elif isinstance(node, ast.If):
            yield node, line, "if … → if False (body skipped)", _attribute(node, "test", ast.Constant(False))
        elif isinstance(node, ast.Raise):
            yield node, line, "raise removed", _setter(*slots[id(node)], ast.Pass())


def _setter(items: list, index: int, value: object) -> Callable[[], None]:
    def apply() -> None:
        items[index] = value

    return apply


def _attribute(node: ast.AST, name: str, value: object) -> Callable[[], None]:
    def apply() -> None:
        setattr(node, name, value)

    return apply


def mutants(target: str) -> list[Mutant]:
    module, qualname = target.split(":")
    tree = ast.parse(_source_of(module).read_text(encoding="utf-8"))
    return [Mutant(target, i, line, change) for i, (_, line, change, _) in enumerate(_sites(_function(tree, qualname)))]


def mutated_code(mutant: Mutant):
    """The target module compiled with `mutant` applied."""
    module, qualname = mutant.target.split(":")
    path = _source_of(module)
    tree = ast.parse(path.read_text(encoding="utf-8"))
    sites = list(_sites(_function(tree, qualname)))
    sites[mutant.index][3]()
    ast.fix_missing_locations(tree)
    return compile(tree, str(path), "exec")


class _MutantFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def __init__(self, name: str, path: Path, code) -> None:
        self.name, self.path, self.code = name, path, code

    def find_spec(self, fullname, path=None, target=None):
        if fullname != self.name:
            return None
        return importlib.util.spec_from_file_location(fullname, self.path, loader=self)

    def create_module(self, spec):
        return None

    def exec_module(self, module) -> None:
        exec(self.code, module.__dict__)


def seeded_code(name: str):
    """The module of seeded bug `name` compiled with its text change (which must be found once)."""
    _, module, text, replacement = SEEDED[name]
    path = _source_of(module)
    source = path.read_text(encoding="utf-8")
    if source.count(text) != 1:
        raise SystemExit(f"mutate: the seeded bug {name!r} no longer matches {module} (edit SEEDED)")
    return compile(source.replace(text, replacement), str(path), "exec")


def _child(target: str, which: str, pytest_args: list[str]) -> int:
    """Run pytest with `target`'s module served mutated: mutant number `which`, or with the seeded
    bug of that name when `target` is "seeded"."""
    import pytest  # the test runner, only in the child

    if target == "seeded":
        module, code = SEEDED[which][1], seeded_code(which)
    else:
        module, code = target.split(":")[0], mutated_code(Mutant(target, int(which), 0, ""))
    sys.meta_path.insert(0, _MutantFinder(f"{PACKAGE}.{module}", _source_of(module), code))
    return int(pytest.main(pytest_args))


def run_mutant(mutant: Mutant, tests: tuple[str, ...], timeout: float) -> str:
    """ "killed", "survived" or "timeout" (a hang counts as killed by the caller's judgement)."""
    return _run_child(mutant.target, str(mutant.index), tests, timeout)


def _run_child(target: str, which: str, tests: tuple[str, ...], timeout: float) -> str:
    command = [sys.executable, "-m", f"{PACKAGE}.tools.mutate", "--child", target, which, "--",
               "-x", "-q", "-p", "no:cacheprovider", "-W", "ignore", *tests]  # fmt: skip
    try:
        done = subprocess.run(command, cwd=ROOT, capture_output=True, timeout=timeout, env={**os.environ})
    except subprocess.TimeoutExpired:
        return "timeout"
    return "survived" if done.returncode == 0 else "killed"


def _run_seeded(groups: list[str], timeout: float, as_json: bool) -> int:
    """Each seeded bug of `groups` against its group's tests: caught or missed."""
    report = {}
    for name, (group, *_) in SEEDED.items():
        if group in groups:
            report[name] = {"group": group, "outcome": _run_child("seeded", name, GROUPS[group][1], timeout)}
            if not as_json:
                print(f"{group}: {name}: {report[name]['outcome']}", flush=True)
    if as_json:
        print(json.dumps(report, indent=1))
    elif report:
        missed = [name for name, r in report.items() if r["outcome"] == "survived"]
        print(f"seeded bugs: {len(report)}, caught {len(report) - len(missed)}, missed {len(missed)}")
    return 0


PROG = "python -m tensegrity_roll.tools.mutate"


@one_line_errors(PROG)
def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("--group", action="append", choices=sorted(GROUPS), help="a group to run (default: all)")
    parser.add_argument("--list", action="store_true", help="list the mutants without running the tests")
    parser.add_argument("--seeded", action="store_true",
                        help="seed the known bugs (SEEDED) back, not the operator mutants")  # fmt: skip
    parser.add_argument("--timeout", type=float, default=300.0, help="s of wall clock a mutant's tests may take")
    parser.add_argument("--json", action="store_true", help="one JSON object: per group mutants, killed, survivors")
    parser.add_argument("--child", nargs=2, metavar=("TARGET", "INDEX"), help=argparse.SUPPRESS)
    args, rest = parser.parse_known_args(argv)
    if args.child:
        return _child(args.child[0], args.child[1], [a for a in rest if a != "--"])
    if rest:
        parser.error(f"unrecognised arguments: {' '.join(rest)}")
    if not args.timeout > 0:
        parser.error("--timeout must be positive")
    if args.seeded:
        return _run_seeded(args.group or list(GROUPS), args.timeout, args.json)
    report = {}
    for group in args.group or list(GROUPS):
        targets, tests = GROUPS[group]
        found = [m for target in targets for m in mutants(target)]
        if args.list:
            for m in found:
                print(f"{group}: {m.target} line {m.line}: {m.change}")
            continue
        began, survivors, timeouts = time.monotonic(), [], 0
        for m in found:
            outcome = run_mutant(m, tests, args.timeout)
            timeouts += outcome == "timeout"
            if outcome == "survived":
                survivors.append(m)
                if not args.json:
                    print(f"  survived: {m.target} line {m.line}: {m.change}", flush=True)
        seconds = round(time.monotonic() - began, 1)
        report[group] = {"mutants": len(found), "killed": len(found) - len(survivors), "timeouts": timeouts,
                         "survivors": [vars(m) for m in survivors], "seconds": seconds}  # fmt: skip
        if not args.json:
            print(f"{group}: {len(found)} mutants, {len(found) - len(survivors)} killed ({timeouts} by timeout), "
                  f"{len(survivors)} survived  [{report[group]['seconds']} s]", flush=True)  # fmt: skip
    if args.json:
        print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
