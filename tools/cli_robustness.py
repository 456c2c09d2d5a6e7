"""`tensegrity robustness`'s parser, without numpy: the trials (`tools.robustness`) load on `run`.

The command's description is the docstring of `tools/robustness.py`, read from its source, so
that `tensegrity robustness --help` says what a trial is without importing numpy and MuJoCo's
world.
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
from pathlib import Path

# the release moments of `policies.policy.RELEASES` (that module imports numpy; a test
# checks they agree)
RELEASES = ("tip", "commit", "strike", "settle")
TRIALS = "tensegrity_roll.tools.robustness"


def description() -> str | None:
    """The docstring of `tools/robustness.py`, parsed from its source (not imported)."""
    spec = importlib.util.find_spec(TRIALS)
    if spec is None or spec.origin is None:
        return None
    return ast.get_docstring(ast.parse(Path(spec.origin).read_text(encoding="utf-8")), clean=False)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's flags, and its description (in place of this module's docstring)."""
    parser.description = description()
    parser.add_argument("robot", help="shipped robot name or robot file")
    parser.add_argument("--library", metavar="FILE", help="policy library (default: the shipped one)")
    parser.add_argument("--policy", action="append", default=[], metavar="ID",
                        help="only this policy: index in the library or a step type (repeatable)")
    parser.add_argument("--trials", type=int, default=20, help="trials per policy (default 20)")
    parser.add_argument("--release", choices=RELEASES, default=None,
                        help="when the command returns to the neutral (default: the policy's own moment when its "
                             "library records one, else the controller's)")
    parser.add_argument("--release-angle", type=float, default=None, metavar="DEG",
                        help="for --release commit: degrees beyond the edge (default: the controller's)")
    parser.add_argument("--deformation", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                        help="range of the deformation fraction (default 0.6 1.0; 1 1: full deformation)")
    parser.add_argument("--nominal", action="store_true", help="no perturbation (every trial the same world)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the perturbations (default 0)")
    parser.add_argument("--workers", type=int, default=2, help="local processes (default 2)")
    parser.add_argument("--scheduler", help="Dask scheduler address (default: local processes)")
    parser.add_argument("--out", metavar="DIR", help="write the PNG and the per-trial JSON here")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def run(args: argparse.Namespace) -> int:
    from tensegrity_roll.tools import robustness

    return robustness.run(args)
