"""The workstation tools' own command lines (`python -m tensegrity_roll.tools.NAME`): bad input is
one line and exit status 2, never a traceback, and an output that cannot be written is refused
before the long computation starts."""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tensegrity_roll.tools import atlas, benchmark, build_libraries, failure_survey, robot_path

TOOLS = Path(build_libraries.__file__).parent


def with_main() -> list[str]:
    """The tools modules that define a top-level `main` (found in their source, not imported)."""
    return sorted(path.stem for path in TOOLS.glob("*.py")
                  if any(isinstance(node, ast.FunctionDef) and node.name == "main"
                         for node in ast.parse(path.read_text(encoding="utf-8")).body))  # fmt: skip


def one_line(capsys, code: int) -> str:
    """The one line of standard error of a main that returned `code`, checked to be a one-line error."""
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_every_tools_main_ends_bad_input_the_one_shared_way():
    names = with_main()
    assert {"atlas", "build_libraries", "failure_survey", "robotgen", "benchmark"} <= set(names)
    for name in names:
        main = importlib.import_module(f"tensegrity_roll.tools.{name}").main
        assert getattr(main, "one_line_errors", None) == f"python -m tensegrity_roll.tools.{name}", name


@pytest.mark.parametrize(("module", "args", "line"), [
    (atlas, ["nosuch"], "python -m tensegrity_roll.tools.atlas: error: unknown robot 'nosuch'"),
    (build_libraries, ["nosuch", "--out", "{tmp}"],
     "python -m tensegrity_roll.tools.build_libraries: error: unknown robot 'nosuch'"),
])  # fmt: skip
def test_a_tools_error_is_one_line_naming_the_tool(capsys, tmp_path, module, args, line):
    code = module.main([a.format(tmp=tmp_path) for a in args])
    assert one_line(capsys, code).startswith(line)


def test_the_benchmarks_own_main_turns_its_error_into_one_line(capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["benchmark", "--repeat", "0"])
    assert one_line(capsys, benchmark.main()) == (
        "python -m tensegrity_roll.tools.benchmark: error: --repeat must be at least 1, got 0\n")


@pytest.mark.parametrize(("module", "args", "message"), [
    (atlas, ["six-rod", "--workers", "0"], "argument --workers: must be at least 1, got 0"),
    (build_libraries, ["six-rod", "--workers", "0"], "argument --workers: must be at least 1, got 0"),
    (failure_survey, ["--six-pairs", "-3"], "argument --six-pairs: must be at least 0, got -3"),
    (failure_survey, ["--budget", "-1"], "argument --budget: must be a finite number greater than 0, got -1"),
    (failure_survey, ["--budget", "nan"], "argument --budget: must be a finite number greater than 0, got nan"),
    (robot_path, ["--only", "nosuch"], "--only: no scenario named nosuch (there are nominal, killed, "
                                       "stalled, terminated, cable_break, injected, dynamic)"),
])  # fmt: skip
def test_counts_no_computation_can_use_are_parser_errors(capsys, module, args, message):
    """Once a traceback from the process pool or numpy (or, for a budget ≤ 0 or an unknown scenario, a
    run of nothing that exited 0)."""
    with pytest.raises(SystemExit) as leave:
        module.main(args)
    err = capsys.readouterr().err
    assert leave.value.code == 2 and err.count("\n") == 1 and f"error: {message} (" in err


def test_run_as_a_module_a_tools_error_is_one_line_and_status_2():
    done = subprocess.run([sys.executable, "-m", "tensegrity_roll.tools.atlas", "nosuch"], capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith("python -m tensegrity_roll.tools.atlas: error: unknown robot 'nosuch'")
    assert done.stderr.count("\n") == 1


@pytest.mark.parametrize(("module", "work", "args", "message"), [
    (build_libraries, "build", ["six-rod", "--out", "{file}"],
     "--out: cannot write '{file}/six-rod.yaml': '{file}' is a file, not a folder"),
    (build_libraries, "select_into", ["six-rod", "twelve-rod", "--reuse", "--dynamic", "1", "--out", "{dir}"],
     "--out: cannot write '{dir}/twelve-rod.yaml': it is a folder, not a file"),
    (failure_survey, "run_survey", ["--out", "{file}"],
     "--out: cannot write '{file}/failure-survey.json': '{file}' is a file, not a folder"),
    (failure_survey, "run_survey", ["--out", "{dir}"],
     "--out: cannot write '{dir}/failure-survey.md': it is a folder, not a file"),
])  # fmt: skip
def test_an_unwritable_output_is_refused_before_the_work_starts(capsys, tmp_path, monkeypatch, module, work, args,
                                                                 message):  # fmt: skip
    places = {"file": tmp_path / "taken", "dir": tmp_path / "out"}
    places["file"].write_text("x")
    for name in ("twelve-rod.yaml", "failure-survey.md"):  # a folder where an output file should be
        (places["dir"] / name).mkdir(parents=True)

    def started(*args, **kwargs):
        raise AssertionError(f"{work} started before the output was checked")

    monkeypatch.setattr(module, work, started)
    code = module.main([a.format(**places) for a in args])
    assert one_line(capsys, code) == f"{module.PROG}: error: {message.format(**places)}\n"


def relax_row(setting: str, seconds: float, length_error: float) -> dict:
    return {"kind": "relax", "setting": setting, "seconds": seconds, "iterations": 20.0, "length_error": length_error,
            "h_error": 1e-9, "converged": 1.0}  # fmt: skip


def test_tradeoff_says_in_words_what_it_did_not_recommend_and_its_json_keeps_null():
    from tensegrity_roll.tools.tradeoff import markdown, recommend

    rows = [relax_row("tol 1e-6 N", 1e-3, 1e-9), relax_row("tol 1e-2 N", 1e-4, 1e-3)]
    advice = recommend(rows)  # as `tensegrity tradeoff --no-search` has it
    assert advice == {"onboard_relax": "tol 1e-6 N", "workstation_relax": "tol 1e-6 N", "onboard_search": None,
                      "workstation_search": None}  # fmt: skip
    text = markdown("six-rod (CO)", rows, advice, "test machine")
    assert "None" not in text and "| elastic energy over the neutral (J) |" in text
    assert "- onboard search: not searched (--no-search)\n" in text and "- onboard relax: tol 1e-6 N\n" in text
    searched = [*rows, {"kind": "search", "setting": "greedy", "seconds": 0.1, "iterations": 91, "h": 0.01,
                        "energy": 3.0, "lands_as_intended": False}]  # fmt: skip
    assert "- workstation search: no search found a policy that verifies\n" in markdown(
        "six-rod (CO)", searched, recommend(searched), "test machine")
    too_coarse = [relax_row("tol 1e-2 N", 1e-4, 1e-3)]
    assert "- onboard relax: no relaxation setting of the paper's model converged" in markdown(
        "six-rod (CO)", too_coarse, recommend(too_coarse), "test machine")


# the PNGs: every mark named in a legend, and no legend over the data --------------------------------------
@pytest.fixture
def drawn(monkeypatch):
    """The figures the plots would save, laid out and drawn as `plots._save` does, not written."""
    from tensegrity_roll.tools import plots

    pyplot, figures = plots._pyplot(), []

    def keep(plt, figure, path):
        figure.tight_layout()
        figure.canvas.draw()
        figures.append(figure)
        return path

    monkeypatch.setattr(plots, "_save", keep)
    yield figures
    for figure in figures:
        pyplot.close(figure)


def legend_texts(axes) -> list[str]:
    legend = axes.get_legend()
    return [] if legend is None else [text.get_text() for text in legend.get_texts()]


def test_the_mgmc_best_shape_plot_names_what_it_draws(six_rod, six_neutral, tmp_path, drawn):
    from tensegrity_roll.tools.plots import plot_shape

    plot_shape(six_rod, six_neutral.positions[0], 0, tmp_path, "six-rod-best-shape")
    perspective, above = drawn[0].axes
    assert set(legend_texts(perspective)) == {"rod", "cable", "base polygon", "centre of mass", "GCoM (on the ground)"}
    assert all(label.endswith("(m)") for label in (perspective.get_xlabel(), perspective.get_ylabel(),
                                                   perspective.get_zlabel(), above.get_xlabel()))  # fmt: skip
    assert list(above.get_zticks()) == []  # seen from above, the height ticks would pile up on one spot


def test_the_tradeoff_plot_names_every_row_and_says_which_policy_does_not_verify(tmp_path, drawn):
    from tensegrity_roll.tools.tradeoff import plot

    search = [{"kind": "search", "setting": name, "seconds": seconds, "iterations": 10, "h": h, "energy": 1.0,
               "lands_as_intended": ok} for name, seconds, h, ok in
              [("greedy, 2 levels", 0.07, -0.009, True), ("MGMC 5 × 100", 0.4, 0.006, False)]]  # fmt: skip
    plot([relax_row("tol 1e-6 N", 1e-3, 1e-9), relax_row("float32, tol 1e-3", 1e-3, 1e-6), *search],
         tmp_path / "t.png", "six-rod")  # fmt: skip
    left, right = drawn[0].axes
    assert legend_texts(left) == ["tol 1e-6 N", "float32, tol 1e-3"]
    assert legend_texts(right)[:2] == ["greedy, 2 levels", "MGMC 5 × 100 (hollow: does not verify)"]
    assert right.lines[1].get_markerfacecolor() == "none" and right.lines[0].get_markerfacecolor() != "none"


def overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_the_robustness_legend_stands_beside_the_bars_not_over_them(tmp_path, drawn):
    from tensegrity_roll.tools.robustness import OUTCOMES, plot

    rows = [{"policy": k, "step_type": "CO", "method": "greedy", **{f"{o}_rate": float(o == "success") for o in
                                                                   OUTCOMES}} for k in range(3)]  # fmt: skip
    plot(rows, tmp_path / "r.png", "six-rod")
    axes = drawn[0].axes[0]
    assert legend_texts(axes) == ["success", "over roll", "wrong edge", "no tip", "unsettled"]
    assert not overlaps(axes.get_legend().get_window_extent(), axes.get_window_extent())


def test_the_bench_path_legend_does_not_hide_the_goal(six_rod, tmp_path, drawn):
    from tensegrity_roll.tools.plots import plot_path

    path = [[0.19 * k, 0.05 * (-1) ** k - 0.03 * k] for k in range(11)]  # `make bench`: 10 steps toward (3, 0)
    triangles = [np.array([[x - 0.1, y - 0.1], [x + 0.1, y - 0.1], [x, y + 0.1]]) for x, y in path[1:]]
    plot_path(six_rod, path, triangles, (3.0, 0.0), tmp_path / "p.png", "bench")
    axes = drawn[0].axes[0]
    legend, goal = axes.get_legend().get_window_extent(), axes.transData.transform((3.0, 0.0))
    assert not legend.contains(*goal) and not overlaps(legend, axes.get_window_extent())


def test_the_mgmc_line_says_which_energy_it_prints_and_in_what_unit(capsys):
    from tensegrity_roll.onboard.app.cli import main

    search = ["mgmc", "six-rod", "--step", "CO", "--generations", "1", "--samples", "4", "--seed", "0"]
    main([*search, "--json"])
    energy = json.loads(capsys.readouterr().out)["energy"]  # J: the cables' elastic energy less the neutral's
    main(search)
    assert f"elastic energy in the cables {energy:+.3f} J over the neutral shape" in capsys.readouterr().out
