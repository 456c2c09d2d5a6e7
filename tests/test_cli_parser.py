"""The parser itself: subcommands imported lazily, nested verbs, every command reachable."""

from __future__ import annotations

import subprocess
import sys
import types
from pathlib import Path

import pytest
from tensegrity_roll.onboard.app import cli
from tensegrity_roll.onboard.app.commands import Verb

ROOT = Path(__file__).resolve().parent.parent
PROBE = """
import contextlib, io, sys
from tensegrity_roll.onboard.app.cli import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    try:
        main({argv!r})
    except SystemExit:
        pass
watched = ("tensegrity_roll.onboard.app.commands.", "tensegrity_roll.tools")
loaded = sorted(m for m in sys.modules if m.startswith(watched) or m == "numpy")
print(" ".join(loaded) or "-", "|", "COMMAND" in out.getvalue() or "VERB" in out.getvalue())
"""


def imported_by(argv: list[str]) -> tuple[list[str], bool]:
    process = subprocess.run([sys.executable, "-c", PROBE.format(argv=argv)], cwd=ROOT, capture_output=True,
                             text=True, timeout=120)  # fmt: skip
    assert process.returncode == 0, process.stderr
    loaded, helped = process.stdout.rsplit("|", 1)
    return [m for m in loaded.split() if m != "-"], helped.strip() == "True"


def test_top_level_help_imports_no_subcommand_and_no_numpy():
    loaded, helped = imported_by(["--help"])
    assert helped and loaded == []


def test_a_subcommand_imports_only_its_own_module():
    loaded, helped = imported_by(["policy", "--help"])
    assert helped and loaded == ["tensegrity_roll.onboard.app.commands.policy"]


def test_every_command_is_built_with_a_handler():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, cli.argparse._SubParsersAction))
    assert set(sub.choices) == set(cli.COMMANDS)
    args = parser.parse_args(["policy", "check", "six-rod", "--step", "OC"])
    assert args.action == "check" and args.library == "six-rod" and args.step == "OC" and callable(args.handler)


def test_nested_verbs_get_the_shared_and_their_own_arguments(monkeypatch, capsys):
    calls = []
    module = types.ModuleType("tensegrity_roll.fake_hw", "`tensegrity hw VERB`: a nested command.")
    module.add_arguments = lambda parser: parser.add_argument("--config", required=True)
    module.VERBS = {
        "scan": Verb("list the boards", None, lambda args: calls.append(("scan", args.config)) or 0),
        "jog": Verb("move one cable", lambda parser: parser.add_argument("cable"),
                    lambda args: calls.append(("jog", args.config, args.cable)) or 3),
    }  # fmt: skip
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(cli.COMMANDS, "hw", (module.__name__, "the hardware, verb by verb"))
    assert cli.main(["hw", "scan", "--config", "robot.yaml"]) == 0
    assert cli.main(["hw", "jog", "0-4", "--config", "c.yaml"]) == 3
    assert calls == [("scan", "robot.yaml"), ("jog", "c.yaml", "0-4")]
    with pytest.raises(SystemExit) as leave:
        cli.main(["hw", "--config", "c.yaml"])
    assert leave.value.code == 2 and "VERB" in capsys.readouterr().err


HEAVY_PARSERS: tuple[str, ...] = ()  # every command's parser is light
LIGHT_PROBE = """
import sys
from tensegrity_roll.onboard.app import cli
for name in sorted(set(cli.COMMANDS) - set({heavy!r})):
    cli.build_parser([name, "--help"])
    if "numpy" in sys.modules:
        print(name)
        break
else:
    print("-")
"""


def test_subcommand_parsers_import_no_numpy():
    """Building any subcommand's parser (what `tensegrity NAME --help` does) stays light: no numpy."""
    process = subprocess.run([sys.executable, "-c", LIGHT_PROBE.format(heavy=HEAVY_PARSERS)], cwd=ROOT,
                             capture_output=True, text=True, timeout=120)  # fmt: skip
    assert process.returncode == 0, process.stderr
    assert process.stdout.strip() == "-", f"building `tensegrity {process.stdout.strip()}`'s parser imports numpy"


def test_robustness_parser_offers_the_controllers_release_moments_and_the_trials_description():
    from tensegrity_roll.policies.policy import RELEASES
    from tensegrity_roll.tools import cli_robustness, robustness

    assert cli_robustness.RELEASES == RELEASES
    help_text = cli.build_parser(["robustness", "--help"])._subparsers._group_actions[0].choices["robustness"]
    assert help_text.description == robustness.__doc__ and "--release" in help_text.format_help()
