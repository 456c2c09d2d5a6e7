"""What a newcomer and a fuzzer hit: one-line errors (status 2) instead of tracebacks, input that
must not pass silently, messages in the user's terms, the small tools and outputs they asked for."""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from tensegrity_roll.onboard.app import bench as bench_module
from tensegrity_roll.onboard.app.cli import build_parser, main
from tensegrity_roll.onboard.core import atomic
from tensegrity_roll.onboard.model.robot_files import robot_text
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.policies.library import load_shipped_library
from tensegrity_roll.tools import plots

BINARY = b"\x89PNG\r\n\x1a\n\xff\xfe\x00binary"


def cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(capsys, *args: str) -> str:
    code, _, err = cli(capsys, *args)
    assert code == 2 and err.count("\n") == 1 and err.startswith("tensegrity: error: "), err
    assert "Traceback" not in err
    return err


# tracebacks that became one line --------------------------------------------------------------
@pytest.mark.parametrize("role", ["robot", "lengths", "scene", "library"])
def test_binary_input_files_are_one_line_errors(capsys, tmp_path, role):
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(BINARY)
    args = {"robot": ["relax", str(bad)], "lengths": ["relax", "six-rod", "--lengths", str(bad)],
            "scene": ["bench", "--scene", str(bad), "--out", str(tmp_path)],
            "library": ["policy", "show", str(bad)]}[role]  # fmt: skip
    assert "is not UTF-8 text" in one_line_error(capsys, *args)


@pytest.mark.parametrize("args", [["relax", "six-rod", "--lengths", "{dir}"], ["relax", "{dir}"],
                                  ["robot", "{dir}/"], ["run", "--config", "{dir}"]])  # fmt: skip
def test_a_directory_is_named_a_directory(capsys, tmp_path, args):
    assert "is a directory, not a file" in one_line_error(capsys, *[a.format(dir=tmp_path) for a in args])


@pytest.mark.parametrize("command", ["run", "emulate"])
def test_a_binary_run_config_is_a_one_line_error(capsys, tmp_path, command):
    bad = tmp_path / "config.yaml"
    bad.write_bytes(BINARY)
    assert "is not UTF-8 text" in one_line_error(capsys, command, "--config", str(bad))


@pytest.mark.parametrize("args", [
    ["bench", "--out", "{file}"],
    ["mgmc", "six-rod", "--step", "CO", "--generations", "1", "--samples", "2", "--plot", "{file}"],
    ["tradeoff", "six-rod", "--out", "{file}", "--no-search"],
])  # fmt: skip
def test_an_output_folder_that_is_a_file_is_a_one_line_error(capsys, tmp_path, args):
    file = tmp_path / "taken"
    file.write_text("x")
    assert "is a file, not a folder" in one_line_error(capsys, *[a.format(file=file) for a in args])


@pytest.mark.parametrize(("args", "message"), [
    (["tradeoff", "six-rod", "--repeat", "0", "--no-search"], "--repeat and --workers must be at least 1"),
    (["greedy", "six-rod", "--step", "CO", "--budget", "0"], "--budget must be a positive"),
    (["greedy", "six-rod", "--step", "CO", "--budget", "-1"], "--budget must be a positive"),
    (["greedy", "six-rod", "--step", "CO", "--levels", "1"], "--levels must be at least 2"),
    (["benchmark", "--repeat", "0"], "--repeat must be at least 1"),
])  # fmt: skip
def test_bad_numbers_are_one_line_errors(capsys, tmp_path, args, message):
    assert message in one_line_error(capsys, *args, *(["--out", str(tmp_path)] if args[0] == "tradeoff" else []))


# silently accepted before -----------------------------------------------------------------------
@pytest.mark.parametrize("args", [["--set", "0-4=5.0"], ["--jammed", "0-4=9"], ["--set", "0-4=0.19"]])
def test_lengths_outside_the_limits_are_refused_unless_allowed(capsys, args):
    assert "outside cable 0-4's limits [0.2, 0.3] m" in one_line_error(capsys, "relax", "six-rod", *args)
    code, out, _ = cli(capsys, "relax", "six-rod", *args, "--allow-out-of-limits", "--json")
    assert code in (0, 1) and json.loads(out)["robot"] == "six-rod"


def test_a_lengths_file_outside_the_limits_is_refused(capsys, tmp_path):
    lengths = tmp_path / "lengths.yaml"
    lengths.write_text("0-4: 0.35\n")
    assert "outside cable 0-4's limits" in one_line_error(capsys, "relax", "six-rod", "--lengths", str(lengths))
    lengths.write_text(yaml.safe_dump([0.3] * 23 + [0.1]))
    assert "[23]: 0.1 m is outside" in one_line_error(capsys, "relax", "six-rod", "--lengths", str(lengths))


def test_a_library_policy_outside_the_limits_never_loads(capsys, tmp_path):
    data = yaml.safe_load((REPO / "policies" / "library" / "six-rod.yaml").read_text(encoding="utf-8"))
    data["policies"][0]["lengths"][0] = 0.35
    library = tmp_path / "library.yaml"
    library.write_text(yaml.safe_dump(data))
    assert "policies[0].lengths[0]: 0.35 m is outside [0.2, 0.3] m" in one_line_error(capsys, "policy", "show",
                                                                                      str(library))  # fmt: skip


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d.update(rod_contct=True), "robot file: unknown field 'rod_contct' (did you mean 'rod_contact'?)"),
    (lambda d: d["cable_defaults"].update(stiffnes=d["cable_defaults"].pop("stiffness")),
     "cable_defaults: unknown field 'stiffnes' (did you mean 'stiffness'?)"),
    (lambda d: d["nodes"][0].update(mas=1.0), "nodes[0]: unknown field 'mas'"),
    (lambda d: d["faces"][0].update(knd="closed"), "faces[0]: unknown field 'knd'"),
    (lambda d: d.update(rod_contact="yes"), "rod_contact: expected true or false"),
])  # fmt: skip
def test_robot_files_refuse_unknown_fields(capsys, tmp_path, edit, message):
    data = yaml.safe_load(robot_text("six-rod"))
    edit(data)
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    assert message in one_line_error(capsys, "robot", str(robot), "--json")


@pytest.mark.parametrize(("faults", "message"), [
    ([{"kind": "cable_break", "cable": "0-4", "at_step": 4}], "faults[0].at_step 4 is beyond the scene's 3 steps"),
    ([{"kind": "jam", "cable": "0-10", "at_step": 1, "duration": 1.0}], "faults[0] (jam): unknown field 'duration'"),
    ([{"kind": "imu_dropout", "at_step": 1, "cable": "0-4"}], "faults[0] (imu_dropout): unknown field 'cable'"),
    ([{"kind": "cable_break", "cable": "0-1", "at_step": 1}], "scene: faults[0].cable: no cable joins nodes 0 and 1"),
])  # fmt: skip
def test_scene_faults_are_checked_and_errors_say_they_come_from_the_scene(capsys, tmp_path, faults, message):
    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({"robot": "six-rod", "steps": 3, "faults": faults}))
    assert message in one_line_error(capsys, "bench", "--scene", str(scene), "--out", str(tmp_path))


# messages in the user's terms -------------------------------------------------------------------
def test_an_axis_off_the_base_names_the_base_by_its_nodes(capsys):
    err = one_line_error(capsys, "greedy", "six-rod", "--base", "0,4,8", "--axis", "1-7")
    assert "1-7 is not an edge of the base 0,4,8 (its edges: 0-4, 4-8, 8-0)" in err and "face" not in err


def test_a_step_of_the_wrong_kind_reads_as_english(capsys):
    err = one_line_error(capsys, "greedy", "six-rod", "--step", "OC", "--base", "0,4,8", "--axis", "0-4")
    assert "OC goes from an open face to a closed one; the base 0,4,8 is closed" in err and "a open" not in err


# newcomer friction ------------------------------------------------------------------------------
def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.startswith("tensegrity 0.")


def test_every_option_of_every_command_is_described():
    def undescribed(parser: argparse.ArgumentParser, name: str):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub_name, sub in action.choices.items():
                    yield from undescribed(sub, f"{name} {sub_name}")
            elif not action.help and not isinstance(action, argparse._HelpAction):
                yield f"{name} {'/'.join(action.option_strings) or action.dest}"

    assert list(undescribed(build_parser(), "tensegrity")) == []


def test_recompute_json_names_cables_i_j(capsys):
    code, out, _ = cli(capsys, "recompute", "six-rod", "--broken", "0-8", "--base", "0,4,8", "--axis", "0-4",
                       "--json", "--budget", "120")  # fmt: skip  # ends when found: the same result under load
    report = json.loads(out)
    assert report["broken"] == ["0-8"] and all(isinstance(c, str) and "-" in c for c in report["actuated"])
    assert report["step_type"] == "OO"  # 0-8 is an edge of the closed base 0,4,8: with it broken the base is open
    assert code == 0


def test_mgmc_plot_says_which_files_it_wrote(capsys, tmp_path):
    code, out, _ = cli(capsys, "mgmc", "six-rod", "--step", "CO", "--generations", "1", "--samples", "4",
                       "--plot", str(tmp_path / "plots"))  # fmt: skip
    written = [line.split("wrote ", 1)[1] for line in out.splitlines() if "wrote " in line]
    assert code in (0, 1) and len(written) == 2 and all(os.path.isfile(path) for path in written)


def test_benchmark_reports_progress_per_group():
    from tensegrity_roll.tools.benchmark import collect

    heard = []
    figures = collect(1, ["atlas"], heard.append)
    assert heard == ["benchmark: measuring atlas (1/1)"] and "atlas_lookup_ms" in figures


def test_atomic_writer_respects_the_umask_keeps_modes_and_clears_stale_temporaries(tmp_path):
    target = tmp_path / "cache.yaml"
    previous = os.umask(0o027)
    try:
        atomic.write_text_atomic(target, "a")
    finally:
        os.umask(previous)
    assert target.stat().st_mode & 0o777 == 0o640
    target.chmod(0o604)
    stale, fresh = tmp_path / ".cache.yaml.old.tmp", tmp_path / ".cache.yaml.busy.tmp"
    stale.write_text("left by a killed writer")
    fresh.write_text("a concurrent writer's")
    old = time.time() - 2 * atomic.STALE_AFTER
    os.utime(stale, (old, old))
    atomic.write_text_atomic(target, "b")
    assert target.read_text() == "b" and target.stat().st_mode & 0o777 == 0o604
    assert not stale.exists() and fresh.exists()


def test_two_runs_in_the_same_second_get_two_logs(tmp_path):
    first = bench_module.claim_log_path(tmp_path, "run-20250101-000000-sim")
    second = bench_module.claim_log_path(tmp_path, "run-20250101-000000-sim")
    assert first != second and first.exists() and second.exists()


def test_no_rig_is_opened_when_a_library_fails_to_load(capsys, tmp_path, monkeypatch):
    opened = []
    monkeypatch.setattr(bench_module, "make_rig", lambda *a: opened.append(a))
    bad = tmp_path / "atlas.yaml"
    bad.write_text("robot: six-rod\nschema_version: 1\n")
    one_line_error(capsys, "bench", "--atlas", str(bad), "--out", str(tmp_path))
    assert opened == []


def test_the_rig_is_closed_when_the_controller_cannot_start(tmp_path, monkeypatch):
    from tensegrity_roll.hal.rig import make_rig
    from tensegrity_roll.onboard.app.scene import load_scene

    made = []
    monkeypatch.setattr(bench_module, "make_rig", lambda *a: made.append(make_rig(*a)) or made[-1])

    def failing(*args, **kwargs):
        raise RuntimeError("controller failed")

    monkeypatch.setattr(bench_module, "Controller", failing)
    with pytest.raises(RuntimeError):
        bench_module.run_bench(load_scene(None), "sim", 1, tmp_path)
    assert made and made[0].actuators.state.value == "finalized"


def test_bench_text_names_its_faults_and_a_skipped_png(capsys, tmp_path, monkeypatch):
    def no_matplotlib():
        raise plots.TensegrityError("plots need matplotlib: pip install 'tensegrity-roll[tools]'")

    monkeypatch.setattr(plots, "_pyplot", no_matplotlib)
    code, out, _ = cli(capsys, "bench", "--scene", "onboard/app/scenes/six-rod-jam.yaml", "--steps", "2",
                       "--out", str(tmp_path))  # fmt: skip
    assert "fault detected: jam 0-10" in out and "faults seen: jam 0-10" in out
    assert "path PNG skipped: plots need matplotlib" in out and code == 0


def test_the_path_plot_marks_start_steps_faults_and_polygons(six_rod, tmp_path, monkeypatch):
    captured = {}
    monkeypatch.setattr(plots, "_save", lambda plt, figure, path: captured.setdefault("figure", figure) and path)
    square = np.array([[0.0, 0.0], [0.2, 0.0], [0.1, 0.2]])
    events = [{"kind": "cable_break", "label": "cable_break 0-4", "at": [0.1, 0.0]},
              {"kind": "step_failed", "label": "step 2 failed", "at": [0.2, 0.1]}]  # fmt: skip
    plots.plot_path(six_rod, [[0, 0], [0.1, 0.0], [0.2, 0.1]], [square, square + 0.1], (1.0, 0.0),
                    tmp_path / "path.png", "test", events)  # fmt: skip
    axes = captured["figure"].axes[0]
    labels = [text.get_text() for text in axes.get_legend().get_texts()]
    assert {"landed polygon", "GCoM", "start", "cable break", "failed step", "goal"} <= set(labels)
    assert [t.get_text() for t in axes.texts] == ["1", "2"]  # the landings, numbered


# the two small tools ----------------------------------------------------------------------------
def test_evaluate_reproduces_a_shipped_policy_and_draws_it(capsys, six_rod, tmp_path):
    library = load_shipped_library(six_rod)
    policy = next(p for p in library.policies if p.step_type == "CO" and not p.broken)
    lengths = tmp_path / "policy.yaml"
    lengths.write_text(yaml.safe_dump([float(v) for v in policy.lengths]))
    base = stability.format_nodes(six_rod.faces[policy.base].nodes)
    png = tmp_path / "shape.png"
    code, out, _ = cli(capsys, "evaluate", "six-rod", "--lengths", str(lengths), "--base", base,
                       "--axis", f"{policy.axis[0]}-{policy.axis[1]}", "--json", "--png", str(png))  # fmt: skip
    report = json.loads(out)
    assert code == 0 and report["status"] == "converged" and png.stat().st_size > 10_000
    assert report["step_effective_h"] == pytest.approx(policy.heuristic, abs=1e-6)
    assert sorted(report["first_edge"]) == sorted(policy.axis) and report["tips"]
    assert len(report["edges"]) == len(six_rod.faces[policy.base].nodes)
    first = min(report["edges"], key=lambda e: e["h"])
    assert first["axis"] == report["first_edge"] and first["h"] <= 0
    assert report["landing"] == list(six_rod.faces[policy.landing].nodes) and report["landing_kind"] == "open"
    assert report["resting_facet"] == report["base"] and report["energy_change"] == pytest.approx(policy.energy)


def test_evaluate_with_a_step_type_reports_the_base_nearest_to_tipping(capsys, tmp_path):
    lengths = tmp_path / "neutral.yaml"
    lengths.write_text("{}\n")
    code, out, _ = cli(capsys, "evaluate", "six-rod", "--lengths", str(lengths), "--step", "CO", "--json")
    report = json.loads(out)
    assert code == 0 and not report["tips"] and report["base_kind"] == "closed"
    assert all(edge["h"] > 0 for edge in report["edges"]) and report["energy_change"] == pytest.approx(0, abs=1e-9)


def test_policy_show_draws_one_policy(capsys, tmp_path):
    png = tmp_path / "policy.png"
    code, out, _ = cli(capsys, "policy", "show", "six-rod", "--step", "OC", "--png", str(png))
    assert code == 0 and f"wrote {png}" in out and png.stat().st_size > 10_000
    assert "--index 999: not a listed policy" in one_line_error(capsys, "policy", "show", "six-rod", "--png",
                                                                 str(png), "--index", "999")  # fmt: skip


def test_run_help_shows_the_config_example_as_written():
    from tensegrity_roll.onboard.app import run_config

    help_text = build_parser(["run"])._subparsers._group_actions[0].choices["run"].format_help()
    for line in run_config.__doc__.strip().splitlines():
        assert line in help_text.splitlines(), line  # raw formatting: every line kept as it is written
    assert "run_config.py" not in help_text.split("Run configs (YAML)")[0]  # no source file to go and read


REPO = Path(__file__).resolve().parent.parent
DOCS = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]


def test_the_readme_says_how_to_call_tensegrity():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert "source .venv/bin/activate" in readme and "`.venv/bin/tensegrity`" in readme
    assert "tensegrity --version" in readme


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_docs_name_only_files_that_are_in_the_repository(doc):
    """Every repository path a document names (`onboard/…`, `docs/…`, a relative link) exists: no
    design file or note outside the repository."""
    text = doc.read_text(encoding="utf-8")
    named = [t.rstrip(".,:;)").split("::")[0] for t in re.findall(r"`([^`\s]+)`", text)]
    named = [t for t in named if re.match(r"(onboard|hal|policies|tools|tests|docs)/", t) and not set(t) & set("*{<")]
    links = [link for link in re.findall(r"\]\(([^)#\s]+)", text) if "://" not in link]
    missing = [t for t in named if not (REPO / t.split(":")[0]).exists()]
    missing += [link for link in links if not (doc.parent / link).exists()]
    assert missing == []


def test_help_speaks_to_the_user_not_of_the_projects_issues():
    def helps(parser: argparse.ArgumentParser):
        yield parser.format_help()
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    yield from helps(sub)

    texts = list(helps(build_parser()))
    assert len(texts) > 20 and not [t.splitlines()[0] for t in texts if re.search(r"\bissues?\b", t, re.I)]


# outputs that cannot be written, parser errors, an early Ctrl-C, a run without devices ---------------
@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """A folder in which the OS refuses to create files (EROFS), as on a read-only mount; chmod
    cannot make one when the tests run as root."""
    folder = tmp_path / "ro"
    folder.mkdir()
    real_open = os.open

    def refusing(path, flags, *args, **kwargs):
        if flags & (os.O_CREAT | os.O_WRONLY | os.O_RDWR) and Path(os.fsdecode(path)).parent == folder:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.fsdecode(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", refusing)
    return folder


CO_STEP = ["--step", "CO", "--lengths", "{neutral}"]


@pytest.mark.parametrize(("args", "work", "message"), [
    (["bench", "--out", "{ro}", "--steps", "1"], "onboard.app.bench:run_bench", "--out: cannot write '{ro}': "
     "Read-only file system"),
    (["tradeoff", "six-rod", "--out", "{ro}", "--no-search"], "tools.tradeoff:_relax_rows", "--out: cannot write"),
    (["mgmc", "six-rod", "--step", "CO", "--samples", "2", "--plot", "{ro}"], "tools.mgmc:mgmc",
     "--plot: cannot write '{ro}': Read-only file system"),
    (["robustness", "six-rod", "--out", "{file}", "--trials", "1"], "tools.robustness:robustness",
     "--out: cannot write '{file}': it is a file, not a folder"),
    (["recompute", "six-rod", "--broken", "0-8", "--base", "0,4,8", "--axis", "0-4", "--library",
      "{file}/sub/cache.yaml"], "onboard.search.recompute:recompute",
     "--library: cannot write '{file}/sub/cache.yaml': '{file}' is a file, not a folder"),
    (["recompute", "six-rod", "--broken", "0-8", "--base", "0,4,8", "--axis", "0-4", "--library",
      "{ro}/cache.yaml"], "onboard.search.recompute:recompute", "--library: cannot write '{ro}/cache.yaml'"),
    (["emulate", "--config", "six-rod-serial", "--info", "{dir}"], "hal.emulators.realtime:DeviceProcess",
     "--info: cannot write '{dir}': it is a folder, not a file"),
    (["policy", "show", "six-rod", "--png", "{file}/x.png"], None, "cannot write '{file}/x.png': '{file}' is a file"),
    (["policy", "show", "six-rod", "--png", "{ro}/x.png"], None, "cannot write '{ro}/x.png': Read-only file system"),
    (["evaluate", "six-rod", *CO_STEP, "--png", "{dir}"], None, "cannot write '{dir}.png': "),
    (["evaluate", "six-rod", *CO_STEP, "--png", "{file}/x"], None, "cannot write '{file}/x.png': '{file}' is a"),
])  # fmt: skip
def test_an_unwritable_output_is_one_line_and_checked_before_the_work(capsys, tmp_path, read_only, monkeypatch,
                                                                      args, work, message):  # fmt: skip
    places = {"ro": read_only, "file": tmp_path / "taken", "dir": tmp_path / "folder", "neutral": tmp_path / "n.yaml"}
    places["file"].write_text("x")
    places["dir"].mkdir()
    (places["dir"].parent / "folder.png").mkdir()  # `--png folder` writes folder.png: a folder too
    places["neutral"].write_text("{}\n")
    if work is not None:
        module, name = work.split(":")

        def started(*args, **kwargs):
            raise AssertionError(f"{name} started before the output was checked")

        monkeypatch.setattr(f"tensegrity_roll.{module}.{name}", started)
    error = one_line_error(capsys, *[a.format(**places) for a in args])
    assert message.format(**places) in error
    assert sorted(p.name for p in read_only.iterdir()) == []


def test_a_read_only_library_still_answers_a_cached_recompute(capsys, tmp_path, read_only):
    """A library on a read-only root (onboard) answers the lookups it holds; only a new policy needs
    writing, and that is written after the report (so a failed write loses no policy)."""
    step = ["recompute", "six-rod", "--broken", "0-8", "--base", "0,4,8", "--axis", "0-4", "--json", "--library"]
    code, out, _ = cli(capsys, *step, str(tmp_path / "cache.yaml"))
    assert code == 0 and json.loads(out)["cached"] is False
    (read_only / "cache.yaml").write_bytes((tmp_path / "cache.yaml").read_bytes())  # `open` is not refused
    code, out, _ = cli(capsys, *step, str(read_only / "cache.yaml"))
    assert code == 0 and json.loads(out)["cached"] is True


def test_greedy_exits_1_when_its_margin_is_not_met(capsys):
    """The exit status follows the search's goal (h ≤ −margin), not only the tip (h ≤ 0)."""
    code, out, _ = cli(capsys, "greedy", "six-rod", "--step", "CO", "--margin", "0.3", "--max-evaluations", "400",
                       "--json")  # fmt: skip
    report = json.loads(out)
    assert report["heuristic"] <= 0 and report["status"] != "found" and code == 1


def test_a_png_is_replaced_whole_or_not_at_all(tmp_path):
    plt = plots._pyplot()
    target = tmp_path / "x.png"
    target.write_bytes(b"the old plot")
    figure = plt.figure()

    def dying(file, **kwargs):  # writes half a PNG, then the renderer fails
        with open(file, "wb") if isinstance(file, (str, os.PathLike)) else contextlib.nullcontext(file) as stream:
            stream.write(b"\x89PNG half")
        raise RuntimeError("renderer failed")

    figure.savefig = dying
    with pytest.raises(RuntimeError):
        plots._save(plt, figure, target)
    assert target.read_bytes() == b"the old plot" and [p.name for p in tmp_path.iterdir()] == ["x.png"]


def test_a_png_named_without_its_suffix_is_reported_as_written(capsys, tmp_path):
    (tmp_path / "n.yaml").write_text("{}\n")
    code, out, _ = cli(capsys, "evaluate", "six-rod", "--step", "CO", "--lengths", str(tmp_path / "n.yaml"),
                       "--png", str(tmp_path / "shape"))  # fmt: skip
    assert code == 0 and f"wrote {tmp_path / 'shape.png'}\n" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["n.yaml", "shape.png"]


@pytest.mark.parametrize(("args", "line"), [
    (["bench", "--steps", "nan"], "tensegrity bench: error: argument --steps: invalid int value: 'nan'"),
    (["relax", "six-rod", "--frobnicate"], "tensegrity relax: error: unrecognized arguments: --frobnicate"),
    (["policy", "show", "six-rod", "--frob"], "tensegrity policy show: error: unrecognized arguments: --frob"),
    (["policy"], "tensegrity policy: error: the following arguments are required: VERB"),
    ([], "tensegrity: error: the following arguments are required: COMMAND"),
])  # fmt: skip
def test_parser_errors_are_one_line_naming_the_command_and_its_help(capsys, args, line):
    with pytest.raises(SystemExit) as leave:
        main(args)
    command = line.split(": error")[0]
    assert leave.value.code == 2 and capsys.readouterr().err == f"{line} ({command} --help for usage)\n"


def test_the_tools_parser_errors_are_one_line_too(capsys, monkeypatch):
    from tensegrity_roll.tools import benchmark

    monkeypatch.setattr(sys, "argv", ["benchmark", "--repeat", "x"])
    with pytest.raises(SystemExit) as leave:
        benchmark.main()
    prog = "python -m tensegrity_roll.tools.benchmark"
    assert leave.value.code == 2 and capsys.readouterr().err == (
        f"{prog}: error: argument --repeat: invalid int value: 'x' ({prog} --help for usage)\n")


EARLY_CTRL_C = """
import signal, sys
# as from a terminal: a shell without job control starts its background commands with SIGINT
# ignored, and a child inherits that (a suite started with `make test &` would never see the signal)
signal.signal(signal.SIGINT, signal.default_int_handler)
class Blocked:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r}:
            print("importing", flush=True)
            sys.stdin.read()  # until the parent's SIGINT
        return None
sys.meta_path.insert(0, Blocked())
sys.argv = ["tensegrity", "bench", "--steps", "1"]
from tensegrity_roll.onboard.app.console import main
raise SystemExit(main())
"""


@pytest.mark.parametrize("module", ["tensegrity_roll.onboard.app.cli", "tensegrity_roll.onboard.app.commands.bench"])
def test_ctrl_c_while_the_command_line_is_imported_is_one_line_and_130(module):
    """The console script's main, interrupted while it imports the command line or the subcommand
    (the child waits there for the signal: no timing)."""
    child = subprocess.Popen([sys.executable, "-c", EARLY_CTRL_C.format(module=module)], cwd=REPO, text=True,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    try:
        assert child.stdout.readline() == "importing\n"
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=120)
    finally:
        child.kill()
        child.wait()
    assert child.returncode == 130 and err == "tensegrity: interrupted\n"
    assert 'tensegrity = "tensegrity_roll.onboard.app.console:main"' in (REPO / "pyproject.toml").read_text()


def test_a_run_without_its_devices_names_the_port_once_and_says_to_start_them(capsys, tmp_path):
    from tensegrity_roll.onboard.app import named, wiring

    config = (named.FOLDERS["config"] / "six-rod-serial.yaml").read_text()
    config = config.replace("{runtime}/six-rod-serial", str(tmp_path / "absent"))
    (tmp_path / "robot.yaml").write_text(config)
    error = one_line_error(capsys, "run", "--config", str(tmp_path / "robot.yaml"))
    assert f"cannot open serial port '{tmp_path / 'absent'}/imu': No such file or directory; " in error
    assert "Errno" not in error and f"start `tensegrity emulate --config {tmp_path / 'robot.yaml'}` first" in error
    assert "--config six-rod-serial`" in wiring.start_hint(str(named.FOLDERS["config"] / "six-rod-serial.yaml"))


def test_a_port_that_is_there_but_refuses_gets_no_start_hint(capsys, tmp_path):
    """Only a port that does not exist means nothing is running there; one that exists and
    refuses (here a folder: not a serial device) is named with the OS's reason, no emulate hint."""
    from tensegrity_roll.onboard.app import named

    (tmp_path / "there" / "imu").mkdir(parents=True)
    config = (named.FOLDERS["config"] / "six-rod-serial.yaml").read_text()
    (tmp_path / "robot.yaml").write_text(config.replace("{runtime}/six-rod-serial", str(tmp_path / "there")))
    error = one_line_error(capsys, "run", "--config", str(tmp_path / "robot.yaml"))
    assert error == f"tensegrity: error: cannot open serial port '{tmp_path / 'there'}/imu': Is a directory\n"


@pytest.mark.parametrize(("number", "absent"), [(errno.ENODEV, True), (errno.EACCES, False)])
def test_a_can_interface_that_is_not_there_is_absent_one_that_refuses_is_not(monkeypatch, number, absent):
    import can
    from tensegrity_roll.hal.backends.can_backend import CanActuators
    from tensegrity_roll.hal.interfaces import HalError, PortAbsentError

    def refuse(**options):
        raise OSError(number, os.strerror(number))

    monkeypatch.setattr(can, "Bus", refuse)
    actuators = CanActuators(np.full(24, 0.2), np.full(24, 0.3), channel="can9", interface="socketcan",
                             clock=lambda: 0.0)  # fmt: skip
    with pytest.raises(HalError, match=f"cannot open CAN bus socketcan can9: .*{os.strerror(number)}") as raised:
        actuators.configure()
    assert isinstance(raised.value, PortAbsentError) is absent

# device failures are device faults (exit 3), not bad input ---------------------------------------
@pytest.fixture
def silent_port():
    """A pty nobody answers on: a spool board that is plugged in and silent."""
    board, host = os.openpty()
    yield os.ttyname(host)
    os.close(board)
    os.close(host)


@pytest.mark.parametrize("verb", ["scan", "hold", "clear-faults"])
def test_a_silent_board_is_a_device_fault(capsys, silent_port, verb):
    code, out, err = cli(capsys, "hw", verb, "--seconds", "0.05", "--hal", "serial", "--port", silent_port)
    assert "silent: board serial" in out and code == 3
    assert err == "tensegrity: device fault: board serial did not answer within 0.05 s\n"


def test_a_board_that_does_not_activate_is_a_device_fault(capsys, silent_port, monkeypatch):
    from tensegrity_roll.hal import interfaces

    monkeypatch.setattr(interfaces, "ACTIVATION_WAIT", 0.05)
    code, _, err = cli(capsys, "hw", "jog", "0-4", "0.001", "--hal", "serial", "--port", silent_port)
    assert code == 3 and err.startswith("tensegrity: device fault: activation failed: no feedback from the spool")


class _SpinningImu:
    """An IMU that sends samples, none of them at rest (the robot is being carried)."""

    def __init__(self) -> None:
        self.time = 0.0

    def samples(self):
        from tensegrity_roll.hal.interfaces import ImuSample

        self.time += 0.1
        return [ImuSample(self.time, np.array([0.0, 0.0, 9.81]), np.array([0.0, 0.0, 2.0]))]

    def close(self) -> None:
        pass


@pytest.mark.parametrize("imu", ["silent", "spinning"])
def test_run_without_start_tells_a_silent_imu_from_one_that_fits_no_face(tmp_path, monkeypatch, imu):
    from itertools import count

    from tensegrity_roll.onboard.app import robot_run
    from tensegrity_roll.onboard.app.run_config import load_run_config
    from tensegrity_roll.onboard.app.stop_signals import StopSignals

    config = tmp_path / "robot.yaml"
    config.write_text(f"robot: six-rod\nhal: {{kind: can, interface: virtual, channel: imu-{imu}-{os.getpid()}}}\n"
                      f"imu: {{port: 'loop://'}}\nlog: {tmp_path}\n")  # fmt: skip
    if imu == "spinning":
        opened = robot_run.open_hal
        monkeypatch.setattr(robot_run, "open_hal", lambda *a: (opened(*a)[0], _SpinningImu()))
    ticks = count()
    heard = []
    summary, code = robot_run.RobotRun(load_run_config(str(config)), clock=lambda: 0.25 * next(ticks)).execute(
        StopSignals(), 10.0, heard.append)  # a clock that runs fast: the 3 s base deadline passes at once
    if imu == "silent":
        assert code == 3 and summary["outcome"] == "fault: IMU_SILENT"
        assert heard == [f"fault IMU_SILENT: no IMU sample within {robot_run.BASE_DEADLINE} s "
                         "(is the IMU connected and powered?)"]  # fmt: skip
    else:
        assert code == 2 and summary["outcome"].startswith("error: cannot identify the base polygon from the IMU")


# absurd numbers are refused, one line each -------------------------------------------------------
@pytest.mark.parametrize(("kind", "line", "message"), [
    ("scene", "goal: [1.0e300, 0]", "scene: goal[0]: 1e+300 m is outside [-1000, 1000] m"),
    ("scene", "goal: [0, .nan]", "scene: goal[1]: must be finite"),
    ("scene", "imu_noise: {accel: -1}", "scene: imu_noise.accel: -1 m/s² is outside [0, 10] m/s²"),
    ("scene", "ground: {incline_deg: 5, direction_deg: 1.0e300}", "scene: ground.direction_deg: 1e+300° is outside"),
    ("scene", "faults: [{kind: imu_dropout, at_step: 1, duration: -5}]", "scene: faults[0].duration: -5 s is outside"),
    ("config", "goal: [-1.0e300, 0]", "run config: goal[0]: -1e+300 m is outside [-1000, 1000] m"),
    ("config", "controller: {goal_radius: 1.0e300}", "run config: controller.goal_radius must be positive and at most"),
    ("config", "rate_hz: 10", "run config: rate_hz 10 gives a 0.1 s tick period, too long for the boards' 0.1 s "
     "watchdog: rate_hz must be at least 30"),
])  # fmt: skip
def test_absurd_scene_and_run_config_numbers_are_one_line_errors(capsys, tmp_path, kind, line, message):
    file = tmp_path / f"{kind}.yaml"
    if kind == "scene":
        file.write_text(f"robot: six-rod\nsteps: 1\n{line}\n")
        args = ["bench", "--scene", str(file), "--out", str(tmp_path)]
    else:
        file.write_text(f"robot: six-rod\nstart: [0, 4, 8]\n{line}\nhal: {{kind: can}}\n")
        args = ["run", "--config", str(file)]
    assert message in one_line_error(capsys, *args)


def test_a_bench_that_starts_at_its_goal_is_done(capsys, tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("robot: six-rod\nsteps: 2\ngoal: [0, 0]\n")
    code, out, _ = cli(capsys, "bench", "--scene", str(scene), "--out", str(tmp_path), "--no-plot")
    assert "goal reached before the first of 2 steps: 0 landings" in out and code == 0


@pytest.mark.parametrize(("flags", "cause"), [(["--max-iterations", "30", "--no-polish"], "iteration cap"),
                                             (["--tol", "1e-15"], "stalled")])
def test_relax_at_its_cap_says_why(capsys, flags, cause):
    """The result's reason for `cap` (the iteration cap, or a stall) is printed, not only the status."""
    code, out, _ = cli(capsys, "relax", "six-rod", "--set", "0-4=0.2", *flags, "--json")
    report = json.loads(out)
    assert code == 1 and report["status"] == "cap" and report["reason"]
    code, out, _ = cli(capsys, "relax", "six-rod", "--set", "0-4=0.2", *flags)
    why = out.splitlines()[1]
    assert report["reason"].startswith(cause)
    if cause == "iteration cap":
        assert why == "  why: the iteration cap (--max-iterations 30) was reached before every node force was " \
                      "within --tol 1e-06 N"
    else:
        assert why == f"  why: {report['reason']}"


@pytest.mark.parametrize(("outcome", "counts", "stop", "line"), [
    ("stopped", (2, 3, 10), signal.SIGINT, "stopped by Ctrl-C after 2 of 10 steps (1 more begun, not completed)"),
    ("stopped", (2, 2, 3), signal.SIGTERM, "stopped by SIGTERM after 2 of 3 steps"),
    ("steps done", (3, 3, 3), None, "done after 3 of 3 steps"),
    ("time limit", (4, 4, 10), None, "time limit reached after 4 of 10 steps"),
    ("fault: LINK_LOST", (1, 1, 10), None, "device fault (LINK_LOST) after 1 of 10 steps"),
    ("activation failed", (0, 0, 10), None, "the boards did not activate before the first of 10 steps"),
    ("something new", (0, 0, 1), None, "something new before the first of 1 steps"),
])  # fmt: skip
def test_the_last_line_of_run_and_bench_says_what_happened_in_words(outcome, counts, stop, line):
    from tensegrity_roll.onboard.app.ending import ending

    assert ending(outcome, *counts, stop_signal=stop) == line


def test_run_ends_with_its_outcome_in_words(capsys, tmp_path, monkeypatch):
    from tensegrity_roll.hal import interfaces

    monkeypatch.setattr(interfaces, "ACTIVATION_WAIT", 0.05)
    config = tmp_path / "robot.yaml"
    config.write_text(f"robot: six-rod\nstart: [0, 4, 8]\nsteps: 4\nimu: {{port: 'loop://'}}\nlog: {tmp_path}\n"
                      f"hal: {{kind: can, interface: virtual, channel: nobody-{os.getpid()}}}\n")  # fmt: skip
    code, out, err = cli(capsys, "run", "--config", str(config))
    assert code == 3 and json.loads(out)["outcome"] == "activation failed"
    assert err.splitlines()[-1] == "run: the boards did not activate before the first of 4 steps, exit status 3"


@pytest.mark.parametrize(("flag", "value", "message"), [
    ("--energy-weight", "nan", "--energy-weight: must be finite"),
    ("--energy-weight", "-1", "--energy-weight: -1 m/J is outside [0, 1000] m/J"),
    ("--h-target", "nan", "--h-target: must be finite"),
    ("--h-target", "5", "--h-target: 5 m is outside [-1, 1] m"),
])  # fmt: skip
def test_mgmc_refuses_absurd_weights_and_targets(capsys, flag, value, message):
    assert message in one_line_error(capsys, "mgmc", "six-rod", "--step", "CO", flag, value)


@pytest.mark.parametrize(("args", "message"), [
    (["--rod-length", "nan"], "--rod-length must be a positive number, got nan"),
    (["--rod-length", "-0.4"], "--rod-length must be a positive number, got -0.4"),
    (["--mass", "inf"], "--mass must be a positive number, got inf"),
    (["--d-min", "0.5"], "cables[0]: d_min 0.5 m is greater than d_max 0.3 m"),
    (["--out", "{dir}"], "is a directory, not a file"),
])  # fmt: skip
def test_robotgen_refuses_absurd_robots_in_one_line(capsys, tmp_path, args, message):
    from tensegrity_roll.tools import robotgen

    out = ["--out", str(tmp_path / "robot.yaml")] if "--out" not in args else []
    code = robotgen.main(["six-rod", *[a.format(dir=tmp_path) for a in args], *out])
    captured = capsys.readouterr()
    assert code == 2 and captured.err.count("\n") == 1 and message in captured.err, captured.err
    assert not (tmp_path / "robot.yaml").exists()


def test_robotgen_shipped_says_what_it_wrote(capsys, monkeypatch):
    from tensegrity_roll.tools import robotgen

    written = []
    monkeypatch.setattr(robotgen, "write_yaml", lambda document, path: written.append(path))
    assert robotgen.main(["shipped"]) == 0
    assert capsys.readouterr().out.splitlines() == [f"wrote {path}" for path in written] and len(written) == 3


def test_greedy_and_mgmc_say_not_found(capsys):
    code, out, _ = cli(capsys, "mgmc", "six-rod", "--step", "CO", "--generations", "1", "--samples", "3")
    assert code == 1 and out.startswith("six-rod CO: not found (no sample tips), h = +")
    code, out, _ = cli(capsys, "greedy", "six-rod", "--step", "CO", "--max-evaluations", "2")
    assert code == 1 and out.startswith("six-rod CO: not found (the evaluation budget ran out before the goal was "
                                        "met), h = +")  # fmt: skip


def test_greedy_says_at_once_when_the_damaged_structure_has_no_prestress(capsys):
    """A mechanism: not found and why, after the root alone (it used to spend its whole budget)."""
    broken = [a for cable in ("0-4", "0-8", "4-8", "0-10", "0-5") for a in ("--broken", cable)]
    code, out, _ = cli(capsys, "greedy", "six-rod", "--step", "CO", *broken, "--max-evaluations", "200", "--json")
    report = json.loads(out)
    assert code == 1 and report["status"] == "no_prestress" and report["evaluations"] == 1 + 2 * (24 - 5)
    assert report["reason"].startswith("the damaged structure is a mechanism") and report["neutral_prestress"]
    code, out, _ = cli(capsys, "greedy", "six-rod", "--step", "CO", *broken, "--max-evaluations", "200")
    assert code == 1 and out.startswith(f"six-rod CO: not found ({report['reason']}), nothing searched (")
    assert out.count("\n") == 1


@pytest.mark.parametrize("command", ["greedy", "mgmc", "recompute"])
def test_step_help_names_every_step_type(command):
    parser = build_parser([command])._subparsers._group_actions[0].choices[command]
    assert "twelve-rod PD/DP/TD" in parser.format_help()
    assert command == "recompute" or "exit status: 0" in parser.format_help()


@pytest.mark.parametrize(("args", "message"), [
    (["policy", "show", "six-rod", "--step", "XX"], "robot 'six-rod' has no step type 'XX' (choices: CO, OC, OO)"),
    (["relax", "six-rod", "--base", "0,4,8"], "--base and --friction need --gravity"),
    (["relax", "six-rod", "--broken", "0-8", "--jammed", "0-8=0.25"], "cable 0-8 is both --broken and --jammed"),
    (["greedy", "six-rod", "--step", "CO", "--broken", "0-8", "--jammed", "0-8=0.25"], "is both --broken and"),
])  # fmt: skip
def test_options_that_would_be_ignored_are_refused(capsys, args, message):
    assert message in one_line_error(capsys, *args)


@pytest.mark.parametrize(("args", "message"), [
    (["hw", "scan", "--hal", "serial", "--port", "loop://", "--seconds", "nan"], "--seconds must be positive and"),
    (["hw", "jog", "0-4", "0.01", "--hal", "serial", "--port", "loop://", "--timeout", "inf"], "must be positive and"),
    (["hw", "conformance", "--emulated", "--hal", "serial", "--step", "nan"], "--step must be a length in metres"),
    (["robustness", "six-rod", "--release-angle", "nan"], "--release-angle must be in [0, 90] degrees, got nan"),
])  # fmt: skip
def test_nan_times_and_lengths_are_one_line_errors(capsys, args, message):
    assert message in one_line_error(capsys, *args)


@pytest.mark.parametrize("args", [["--deformation", "nan", "1"], ["--deformation", "0.9", "0.5"], ["--holds", "nan"],
                                  ["--mgmc-landing", "0.01", "-1"]])  # fmt: skip
def test_build_libraries_refuses_absurd_ranges_before_searching(capsys, monkeypatch, args):
    from tensegrity_roll.tools import build_libraries

    monkeypatch.setattr(build_libraries, "build", lambda *a: pytest.fail("searched with an absurd range"))
    with pytest.raises(SystemExit) as done:
        build_libraries.main(["six-rod", "--dynamic", "1", *args])
    assert done.value.code == 2 and "error: --" in capsys.readouterr().err


@pytest.mark.parametrize(("log", "message"), [("{file}", "it is a file, not a folder"),
                                               ("{file}/logs", "is a file, not a folder"),
                                               ("{ro}", "Read-only file system")])
def test_a_run_log_that_cannot_be_written_is_refused_before_the_devices(capsys, tmp_path, read_only, monkeypatch,
                                                                         log, message):  # fmt: skip
    from tensegrity_roll.onboard.app import named, robot_run

    def started(*args, **kwargs):
        raise AssertionError("the run started before its log was checked")

    monkeypatch.setattr(robot_run.RobotRun, "execute", started)
    (tmp_path / "taken").write_text("x")
    folder = log.format(file=tmp_path / "taken", ro=read_only)
    config = (named.FOLDERS["config"] / "six-rod-serial.yaml").read_text()
    (tmp_path / "robot.yaml").write_text(re.sub(r"(?m)^log:.*$", f"log: {folder}", config))
    error = one_line_error(capsys, "run", "--config", str(tmp_path / "robot.yaml"))
    assert f"run config: log: cannot write '{folder}'" in error and message in error


def test_bench_says_when_a_scene_fault_is_injected_before_its_step_and_when_it_is_detected(tmp_path):
    from tensegrity_roll.onboard.app.scene import load_scene

    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({"robot": "six-rod", "steps": 3, "start": [0, 4, 8],
                                     "faults": [{"kind": "cable_break", "cable": "0-4", "at_step": 2}]}))  # fmt: skip
    lines: list[str] = []
    bench_module.run_bench(load_scene(str(scene)), "sim", None, tmp_path, lines.append)
    injected = lines.index("step  2: injected before this step: cable_break 0-4")
    assert [line for line in lines[:injected] if "landed" in line] and all(
        line.startswith("step  1: ") for line in lines[:injected])  # after step 1, before step 2
    assert any(re.fullmatch(r"step +\d: fault detected: cable_break 0-4", line) for line in lines[injected:]), lines


@pytest.mark.parametrize("problem", ["edited robot", "missing atlas"])
def test_bench_checks_its_libraries_before_its_header_and_says_what_to_do(capsys, tmp_path, problem):
    args = ["bench", "--steps", "1", "--out", str(tmp_path), "--no-plot"]
    if problem == "edited robot":
        data = yaml.safe_load(robot_text("six-rod"))  # the same name, one mass changed
        data["nodes"][0]["mass"] = 0.3
        (tmp_path / "rb8.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
        args += ["--robot", str(tmp_path / "rb8.yaml")]
    else:
        args += ["--atlas", str(tmp_path / "absent.yaml")]
    code, out, err = cli(capsys, *args)
    assert code == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err, (out, err)
    if problem == "edited robot":
        assert "was made for another definition of six-rod" in err and "a `name:` of its own" in err
        assert "or use a library made for this definition" in err
    else:
        assert f"policy library {str(tmp_path / 'absent.yaml')!r} does not exist" in err


def test_a_missing_board_port_beside_a_present_imu_port_says_to_start_the_devices(capsys, tmp_path):
    from tensegrity_roll.onboard.app import named

    master, slave = os.openpty()  # the IMU's port is there (a pty), the board's is not
    try:
        (tmp_path / "ports").mkdir()
        (tmp_path / "ports" / "imu").symlink_to(os.ttyname(slave))
        config = (named.FOLDERS["config"] / "six-rod-serial.yaml").read_text()
        (tmp_path / "robot.yaml").write_text(config.replace("{runtime}/six-rod-serial", str(tmp_path / "ports")))
        error = one_line_error(capsys, "run", "--config", str(tmp_path / "robot.yaml"))
    finally:
        os.close(master)
        os.close(slave)
    assert f"cannot open serial port '{tmp_path / 'ports'}/board': No such file or directory; " in error
    assert f"start `tensegrity emulate --config {tmp_path / 'robot.yaml'}` first" in error


@pytest.mark.parametrize("verb", [["scan"], ["hold"], ["jog", "0-4", "-0.001"]])
def test_hw_on_a_missing_port_says_to_start_the_devices_as_run_does(capsys, tmp_path, verb):
    from tensegrity_roll.onboard.app import named

    error = one_line_error(capsys, "hw", *verb, "--hal", "serial", "--port", str(tmp_path / "absent"))
    assert f"cannot open serial port '{tmp_path / 'absent'}': No such file or directory; " in error
    assert "start `tensegrity emulate --config CONFIG` first" in error
    config = (named.FOLDERS["config"] / "six-rod-serial.yaml").read_text()
    (tmp_path / "robot.yaml").write_text(config.replace("{runtime}/six-rod-serial", str(tmp_path / "gone")))
    error = one_line_error(capsys, "hw", *verb, "--config", str(tmp_path / "robot.yaml"))
    assert f"start `tensegrity emulate --config {tmp_path / 'robot.yaml'}` first" in error
