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


# duplicate or contradictory inputs: refused, not "the last one wins" -----------------------------
@pytest.mark.parametrize(("args", "message"), [
    (["--set", "0-4=0.2", "--set", "0-4=0.25"], "--set gives cable 0-4 twice"),
    (["--set", "0-4=0.2", "--set", "4-0=0.25"], "--set gives cable 0-4 twice"),
    (["--jammed", "0-4=0.2", "--jammed", "0-4=0.3"], "--jammed gives cable 0-4 twice"),
    (["--broken", "0-4", "--broken", "4-0"], "--broken names cable 0-4 twice"),
    (["--broken", "0-4", "--set", "0-4=0.2"], "both --broken and --set"),
    (["--jammed", "0-4=0.2", "--set", "0-4=0.3"], "both --jammed and --set"),
])  # fmt: skip
def test_relax_refuses_a_cable_given_twice_or_both_ways(capsys, args, message):
    assert message in parser_error(capsys, "relax", "six-rod", *args)


def test_greedy_refuses_a_cable_jammed_twice(capsys):
    err = parser_error(capsys, "greedy", "six-rod", "--step", "CO", "--jammed", "0-4=0.2", "--jammed", "0-4=0.3")
    assert "--jammed gives cable 0-4 twice" in err


@pytest.mark.parametrize(("text", "message"), [
    ('{"0-4": 0.2, "4-0": 0.3}', "'0-4' and '4-0' are the same cable"),
    ('{"0-4": 0.2, "0-4": 0.3}', "key '0-4' is given twice (line 1 and line 1)"),
    ('{"0-4": true}', "True is not a number"),
    ("0-4: 0.2\n0-5: 0.2\n0-4: 0.3\n", "key '0-4' is given twice (line 1 and line 3)"),
])  # fmt: skip
def test_a_lengths_file_with_a_cable_twice_or_a_boolean_is_refused(capsys, tmp_path, text, message):
    path = tmp_path / "lengths.json"
    path.write_text(text)
    assert message in parser_error(capsys, "relax", "six-rod", "--lengths", str(path))


def test_a_robot_file_with_a_key_twice_is_refused_naming_the_key_and_lines(capsys, tmp_path):
    from tensegrity_roll.onboard.model.robot_files import robot_text

    text = robot_text("six-rod")
    assert "\nname:" in text
    path = tmp_path / "twice.yaml"
    path.write_text(text + "name: other\n")
    err = parser_error(capsys, "relax", str(path))
    assert "key 'name' is given twice" in err and f"line {text.count(chr(10)) + 1})" in err


def test_emulate_refuses_a_negative_seed_too(capsys):
    err = parser_error(capsys, "emulate", "--seed", "-1")
    assert "--seed" in err and "-1" in err


def test_a_library_or_calibration_file_with_a_key_twice_is_refused(tmp_path):
    from tensegrity_roll.hal.calibration import CalibrationError, load_calibration
    from tensegrity_roll.onboard.model.robot_files import load_robot
    from tensegrity_roll.policies.library import LIBRARY_DIR, load_library
    from tensegrity_roll.policies.policy import PolicyError

    library = tmp_path / "six-rod.yaml"
    library.write_text((LIBRARY_DIR / "six-rod.yaml").read_text() + "schema_version: 1\n")
    with pytest.raises(PolicyError, match="key 'schema_version' is given twice"):
        load_library(library, load_robot("six-rod"))
    calibration = tmp_path / "calibration.yaml"
    calibration.write_text("robot: six-rod\ncables: {}\nrobot: six-rod\n")
    with pytest.raises(CalibrationError, match="key 'robot' is given twice"):
        load_calibration(calibration, "six-rod", 24)


def test_yaml_merge_keys_may_still_override():
    from tensegrity_roll.onboard.core.yaml_text import load_yaml

    assert load_yaml("x: &a {p: 1}\ny:\n  <<: *a\n  p: 2\n") == {"x": {"p": 1}, "y": {"p": 2}}


def test_a_boolean_is_no_number_in_a_robot_file():
    from tensegrity_roll.onboard.core.errors import TensegrityError
    from tensegrity_roll.onboard.core.validate import finite_number

    with pytest.raises(TensegrityError, match="expected a number, got True"):
        finite_number(True, "cables.stiffness")


@pytest.mark.parametrize(("args", "offered"), [
    (["greedy", "six-rod", "--jammed", "0-8=0.1", "--step", "CO"], False),
    (["recompute", "six-rod", "--jammed", "0-8=0.1", "--step", "CO"], False),
    (["relax", "six-rod", "--jammed", "0-8=0.1"], True),
])  # fmt: skip
def test_an_out_of_limits_length_offers_allow_out_of_limits_only_where_the_flag_exists(capsys, args, offered):
    err = parser_error(capsys, *args)
    assert "outside cable 0-8's limits" in err and ("--allow-out-of-limits" in err) == offered


# robot files: physical values in sane ranges, one line naming the field, no numpy warning -------
def _robot_file(tmp_path, old: str, new: str, count: int = 1):
    from tensegrity_roll.onboard.model.robot_files import robot_text

    text = robot_text("six-rod")
    assert old in text
    path = tmp_path / "edited.yaml"
    path.write_text(text.replace(old, new, count))
    return str(path)


@pytest.mark.parametrize(("old", "new", "message"), [
    ("schema: 1", "schema: 2", "schema 2 is not one this package reads"),
    ("name: six-rod", 'name: ""', "name must not be empty"),
    ("stiffness: 1193.0", "stiffness: 1e300", "cable_defaults.stiffness: 1e+300 N/m is outside"),
    ("stiffness: 1193.0", "stiffness: 1.0e300", "cable_defaults.stiffness: 1e+300 N/m is outside"),
    ("position: [0.325, 0.0, 0.1625]", "position: [1.0e308, 0.0, 0.1625]", "nodes[0].position[0]: 1e+308 m"),
    ("mass: 0.225", "mass: -1.0", "nodes[0].mass: -1 kg is outside [0, 1000] kg"),
    ("d_max: 0.3", "d_max: 1.0e9", "cable_defaults.d_max"),
])  # fmt: skip
def test_robot_file_values_outside_sane_ranges_are_refused(capsys, tmp_path, recwarn, old, new, message):
    err = parser_error(capsys, "relax", _robot_file(tmp_path, old, new))
    assert message in err and not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_robotgen_checks_the_ranges_too(capsys, tmp_path):
    from tensegrity_roll.tools import robotgen

    assert robotgen.main(["six-rod", "--stiffness", "1e300", "--out", str(tmp_path / "r.yaml")]) == 2
    assert "stiffness: 1e+300 N/m is outside" in capsys.readouterr().err and not (tmp_path / "r.yaml").exists()


# small things a newcomer met ---------------------------------------------------------------------
def run_cli(capsys, *args: str) -> tuple[int, str]:
    code = main(list(args))
    return code, capsys.readouterr().out


def test_an_empty_robot_name_is_called_empty(capsys):
    assert "the robot name is empty" in parser_error(capsys, "relax", "")


def test_max_iterations_is_named_by_its_flag(capsys):
    assert "--max-iterations must be at least 1" in parser_error(capsys, "relax", "six-rod", "--max-iterations", "0")


@pytest.mark.parametrize(("png", "message"), [("{tmp}", "is a folder"), (".png", "no file name before '.png'"),
                                              ("", "is empty")])  # fmt: skip
def test_policy_show_png_refuses_a_folder_or_no_name(capsys, tmp_path, png, message):
    err = parser_error(capsys, "policy", "show", "six-rod", "--step", "CO", "--png", png.format(tmp=tmp_path))
    assert message in err and not list(tmp_path.parent.glob(f"{tmp_path.name}.png"))


def test_policy_show_checks_the_index_without_png(capsys):
    assert "--index 99: not a listed policy" in parser_error(capsys, "policy", "show", "twelve-rod", "--index", "99")


def test_policy_show_labels_the_hash_and_lists_the_dynamic_success(capsys):
    code, out = run_cli(capsys, "policy", "show", "six-rod", "--step", "CO")
    head, first = out.splitlines()[:2]
    assert code == 0 and "(robot definition hash " in head and "lands in " in first and "dynamic sweep" in first


def test_counts_of_one_are_singular(capsys):
    code, out = run_cli(capsys, "greedy", "six-rod", "--step", "CO", "--max-evaluations", "1")
    assert code == 1 and "after 1 evaluation in" in out
    code, out = run_cli(capsys, "mgmc", "six-rod", "--step", "CO", "--generations", "1", "--samples", "1")
    assert "1 evaluation in" in out


MECHANISM = [arg for name in ("0-4", "0-8", "4-8", "0-10", "0-5") for arg in ("--broken", name)]


@pytest.mark.parametrize("command", ["greedy", "recompute"])
def test_the_mechanism_line_reads_as_one_sentence(capsys, command):
    _, out = run_cli(capsys, command, "six-rod", "--step", "CO", *MECHANISM)
    assert "prestress the" not in out and "is a mechanism (smallest stiffness" in out
    assert "so the actuators do not determine its shape" in out


def test_mgmc_on_a_mechanism_answers_before_sampling(capsys):
    import json

    code, out = run_cli(capsys, "mgmc", "six-rod", "--step", "CO", "--samples", "10000", *MECHANISM, "--json")
    report = json.loads(out)
    assert code == 1 and report["status"] == "no_prestress" and report["evaluations"] == 0
    assert "is a mechanism" in report["reason"]


def test_mgmc_json_has_a_status_and_its_plot_names_the_step_type(capsys, tmp_path):
    import json

    code, out = run_cli(capsys, "mgmc", "six-rod", "--step", "CO", "--generations", "1", "--samples", "2", "--json",
                        "--plot", str(tmp_path))  # fmt: skip
    report = json.loads(out)
    assert report["status"] == ("found" if code == 0 else "evaluations") and "history" in report
    assert sorted(p.name for p in tmp_path.iterdir()) == ["six-rod-CO-MGMC-history.png", "six-rod-CO-best-shape.png"]


def test_robotgen_says_what_it_wrote(capsys, tmp_path):
    from tensegrity_roll.tools import robotgen

    assert robotgen.main(["sphere", "--rods", "4", "--out", str(tmp_path / "s.yaml")]) == 0
    out = capsys.readouterr().out
    assert out == f"wrote {tmp_path / 's.yaml'}: robot 'sphere-4', 8 nodes, 4 rods, 18 cables\n"
