"""The command line as a user runs it: real processes, JSON keys, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def tensegrity(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    process = subprocess.run([sys.executable, "-m", "tensegrity_roll.onboard", *args], cwd=ROOT, capture_output=True,
                             text=True, timeout=300)  # fmt: skip
    if check and process.returncode != 0:
        raise AssertionError(f"exit {process.returncode}: {process.stderr}")
    return process


def test_robot_json():
    data = json.loads(tensegrity("robot", "twelve-rod", "--json").stdout)
    assert len(data["nodes"]) == 24 and len(data["rods"]) == 12 and len(data["cables"]) == 48
    assert {"nodes", "kind"} <= set(data["faces"][0]) and data["parameters"]["d_neutral"][0] == 0.12


def test_robot_yaml_is_a_loadable_copy(tmp_path):
    copy = tmp_path / "mine.yaml"
    copy.write_text(tensegrity("robot", "six-rod", "--yaml").stdout)
    data = json.loads(tensegrity("robot", str(copy), "--json").stdout)
    assert data["name"] == "six-rod" and len(data["cables"]) == 24


def test_relax_json_with_lengths_file_and_set(tmp_path):
    lengths = tmp_path / "lengths.yaml"
    lengths.write_text("0-4: 0.2\n0-5: 0.2\n")
    data = json.loads(tensegrity("relax", "six-rod", "--lengths", str(lengths), "--set", "8-0=0.25",
                                 "--json").stdout)  # fmt: skip
    for key in ("converged", "status", "positions", "cable_lengths", "tensions", "residual",
                "rod_length_error", "iterations", "energy"):  # fmt: skip
        assert key in data
    assert data["converged"] and data["residual"] <= 1e-6 and len(data["tensions"]) == 24
    assert data["actuation"][0] == 0.2 and data["actuation"][2] == 0.25


def test_relax_broken_and_tolerance():
    data = json.loads(tensegrity("relax", "six-rod", "--broken", "0-4", "--tol", "1e-9", "--json").stdout)
    assert data["converged"] and data["residual"] <= 1e-9 and data["tensions"][0] == 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["relax", "seven-rod"], "unknown robot 'seven-rod'"),
        (["relax", "six-rod", "--set", "0-1=0.2"], "no cable joins nodes 0 and 1"),
        (["relax", "six-rod", "--set", "0-4=nan"], "must be a finite"),
        (["relax", "six-rod", "--tol", "-1"], "--tol must be a positive"),
        (["relax", "six-rod", "--broken", "zero-four"], "not of the form I-J"),
        (["greedy", "six-rod", "--step", "PD"], "no step type 'PD'"),
        (["policy", "show", "/nonexistent.yaml"], "does not exist"),
    ],
)
def test_bad_input_gives_one_line(args, message):
    process = tensegrity(*args, check=False)
    assert process.returncode == 2
    assert message in process.stderr and "Traceback" not in process.stderr
    assert len(process.stderr.strip().splitlines()) == 1


def test_bad_lengths_file(tmp_path):
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps([0.3] * 23))
    process = tensegrity("relax", "six-rod", "--lengths", str(wrong), check=False)
    assert process.returncode == 2 and "expected 24 lengths" in process.stderr


def test_greedy_json():
    data = json.loads(tensegrity("greedy", "six-rod", "--step", "OC", "--json").stdout)
    for key in ("lengths", "actuated", "heuristic", "evaluations", "energy", "base", "axis", "landing", "seconds"):
        assert key in data
    assert data["heuristic"] <= 0 and len(data["lengths"]) == 24


def test_mgmc_json_and_plots(tmp_path):
    data = json.loads(tensegrity("mgmc", "six-rod", "--step", "OC", "--generations", "3", "--samples", "30",
                                 "--delta", "0.01", "--seed", "2", "--workers", "2", "--plot", str(tmp_path),
                                 "--json", check=False).stdout)  # fmt: skip
    for key in ("lengths", "heuristic", "evaluations", "energy", "history"):
        assert key in data
    assert data["evaluations"] == 90 and len(data["history"]) == 3
    assert all(Path(p).stat().st_size > 1000 for p in data["plots"])


def test_policy_check_and_expand():
    process = tensegrity("policy", "check", "six-rod", "--step", "OC")
    assert "24/24 steps verified" in process.stdout
    data = json.loads(tensegrity("policy", "expand", "twelve-rod", "--json").stdout)
    assert len(data["steps"]) == 72 and all(s["found"] for s in data["steps"])


def test_recompute_json_and_cache(tmp_path):
    library = tmp_path / "cache.yaml"
    args = ["recompute", "six-rod", "--broken", "0-4", "--base", "0,4,8", "--axis", "4-8", "--library",
            str(library), "--json", "--budget", "120"]  # fmt: skip  # ends when found: the same result under load
    first = json.loads(tensegrity(*args).stdout)
    for key in ("status", "lengths", "actuated", "heuristic", "evaluations", "seconds", "alternatives"):
        assert key in first
    assert first["status"] == "found" and "0-4" not in first["actuated"] and library.exists()
    second = json.loads(tensegrity(*args).stdout)
    assert second["status"] == "cached" and second["lengths"] == first["lengths"]


def test_recompute_reports_no_prestress():
    broken = [a for cable in ("0-4", "0-8", "4-8", "0-10", "0-5") for a in ("--broken", cable)]
    process = tensegrity("recompute", "six-rod", *broken, "--step", "CO", "--json", check=False)
    data = json.loads(process.stdout)
    assert process.returncode == 1 and data["status"] == "no prestress" and "mechanism" in data["reason"]


def test_tradeoff_json_rows(tmp_path):
    data = json.loads(tensegrity("tradeoff", "six-rod", "--no-search", "--repeat", "1", "--out", str(tmp_path),
                                 "--json").stdout)  # fmt: skip
    assert data["rows"] and all({"setting", "seconds", "iterations", "length_error"} <= set(r) for r in data["rows"])
    loose = next(r for r in data["rows"] if r["setting"] == "tol 0.01 N")
    tight = next(r for r in data["rows"] if r["setting"] == "tol 1e-09 N")
    assert tight["length_error"] < loose["length_error"]
    assert (tmp_path / "tradeoff-six-rod.md").exists() and data["recommended"]["onboard_relax"]


def test_benchmark_prints_figures_with_targets():
    data = json.loads(tensegrity("benchmark", "--only", "atlas", "--only", "hal", "--repeat", "3", "--json").stdout)
    assert data["figures"]["decoder_frames_per_s"] > 0 and "atlas_lookup_ms" in data["met"]
    assert data["figures"]["can_missed_cycles_50hz"] == 0 and data["met"]["can_missed_cycles_50hz"]
    assert data["figures"]["atlas_lookup_ms"] > 0 and data["machine"]
