"""Bad command-line input found by a fuzzer: each one line naming the problem, exit status 2."""

from __future__ import annotations

import pytest
from tensegrity_roll.onboard.app.cli import main


def parser_error(capsys, *args: str) -> str:
    """The one line a bad argument prints (the parser's, or a command's), exit status 2."""
    try:
        code = main(list(args))
    except SystemExit as leave:
        code = leave.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_a_negative_seed_is_refused_by_the_parser(capsys):
    err = parser_error(capsys, "mgmc", "six-rod", "--step", "CO", "--generations", "1", "--samples", "2",
                       "--seed", "-1")  # fmt: skip
    assert "--seed" in err and "-1" in err


@pytest.mark.parametrize(("flag", "value"), [("--generations", "999999999"), ("--samples", "999999999"),
                                             ("--workers", "1000000"), ("--samples", "0")])  # fmt: skip
def test_mgmc_sizes_beyond_memory_are_refused_by_the_parser(capsys, flag, value):
    err = parser_error(capsys, "mgmc", "six-rod", "--step", "CO", flag, value)
    assert flag in err and value in err


def test_robotgen_refuses_a_sphere_too_large_to_build(capsys):
    from tensegrity_roll.tools import robotgen

    with pytest.raises(SystemExit) as leave:
        robotgen.main(["sphere", "--rods", "1000000", "--out", "gen.yaml"])
    err = capsys.readouterr().err
    assert leave.value.code == 2 and "--rods" in err and "at most" in err and err.count("\n") == 1


def test_greedy_refuses_more_levels_than_make_sense(capsys):
    err = parser_error(capsys, "greedy", "six-rod", "--step", "CO", "--levels", "1000000", "--budget", "1")
    assert "--levels" in err and "at most 101" in err
