"""The architecture as a test: every import points down the layer order, and no two files import each other.

The layers, lowest first (docs/architecture.md): a module may import its own layer and the ones
below it, never one above. Imports inside functions count too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "tensegrity_roll"

# (dotted prefix below tensegrity_roll, rank); the longest matching prefix wins
LAYERS = [
    ("onboard.core", 0),
    ("onboard.model", 1),
    ("onboard.physics", 2),
    ("policies", 3),
    ("onboard.search", 4),
    ("hal", 5),
    ("hal.wire", 5),
    ("hal.world", 6),
    ("hal.backends", 7),
    ("hal.emulators", 7),
    ("hal.rig", 8),
    ("hal.conformance", 8),
    ("onboard.autonomy", 9),
    ("onboard.app", 10),
    ("tools", 10),
    ("onboard", 10),  # onboard/__main__.py
]
# what the relaxation and the onboard greedy search load must be numpy and the standard library only
ONBOARD_MINIMAL = ("onboard.physics.relax", "onboard.search.greedy")


def rank(module: str) -> int:
    matches = [(len(prefix), value) for prefix, value in LAYERS if module == prefix or module.startswith(prefix + ".")]
    assert matches, f"{module} belongs to no layer: add it to LAYERS and docs/architecture.md"
    return max(matches)[1]


def modules() -> dict[str, Path]:
    found = {}
    for top in ("onboard", "hal", "policies", "tools"):
        for file in (ROOT / top).rglob("*.py"):
            parts = list(file.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = file
    return found


def imports_of(file: Path) -> set[str]:
    """Every absolute module the file imports (package-internal names without the prefix, others as is)."""
    names = set()
    for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def internal(name: str, known: dict[str, Path]) -> str | None:
    if not name.startswith(PACKAGE + "."):
        return None
    module = name[len(PACKAGE) + 1 :]
    return module if module in known else None


def test_imports_point_down_the_layers():
    known = modules()
    wrong = []
    for module, file in known.items():
        for name in imports_of(file):
            target = internal(name, known)
            if target and rank(target) > rank(module):
                wrong.append(f"{module} (layer {rank(module)}) imports {target} (layer {rank(target)})")
    assert not wrong, "\n".join(sorted(wrong))


def test_no_generic_top_level_imports():
    """Code imports its own modules under tensegrity_roll, never as bare `onboard`, `hal`, `policies`, `tools`."""
    bare = []
    for module, file in modules().items():
        for name in imports_of(file):
            if name.split(".")[0] in ("onboard", "hal", "policies", "tools"):
                bare.append(f"{module} imports {name}")
    assert not bare, "\n".join(bare)


def test_no_import_cycles():
    known = modules()
    graph = {m: {t for n in imports_of(f) if (t := internal(n, known)) and t != m} for m, f in known.items()}
    # a package's __init__ is not a dependency of its submodules for this purpose
    cycles = []
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join([*path[path.index(nxt) :], nxt]))
            elif nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "\n".join(cycles)


def test_relaxation_and_greedy_import_numpy_and_stdlib_only():
    """Everything `relax` and the greedy search load, transitively, is numpy or the standard library."""
    import sys

    known = modules()
    seen, todo, outside = set(), list(ONBOARD_MINIMAL), set()
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        for name in imports_of(known[module]):
            if (target := internal(name, known)) is not None:
                todo.append(target)
            elif name.split(".")[0] not in (PACKAGE, "__future__", *sys.stdlib_module_names, "numpy"):
                outside.add(f"{module} imports {name}")
    assert not outside, "\n".join(sorted(outside))


def test_every_package_folder_is_installed():
    """Every folder with an __init__.py is a listed package; the others listed are data folders
    whose files package-data names (and which exist)."""
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    folders = {
        f"{PACKAGE}." + ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("onboard", "hal", "policies", "tools")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert folders <= listed
    for data in listed - folders:
        folder = ROOT.joinpath(*data.split(".")[1:])
        patterns = setuptools["package-data"][data]
        assert all(any(folder.glob(pattern)) for pattern in patterns), (data, patterns)


def test_shared_argument_checks_live_in_cli_args():
    """A command takes shared argument checks from `onboard.app.cli_args`, not from another
    command's module: `relax` (no search) imports nothing of `commands.greedy`."""
    from tensegrity_roll.onboard.app import cli_args

    relax = imports_of(ROOT / "onboard" / "app" / "commands" / "relax.py")
    assert not [name for name in relax if name.startswith(f"{PACKAGE}.onboard.app.commands")], relax
    assert {f"{PACKAGE}.onboard.app.cli_args.check_failures", f"{PACKAGE}.onboard.app.cli_args.parse_base"} <= relax
    assert callable(cli_args.check_failures) and callable(cli_args.parse_base)
