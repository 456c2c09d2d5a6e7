"""`tensegrity robustness`: perturbation draws, one executed trial, the command line (few, short trials)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from tensegrity_roll.policies.library import load_shipped_library
from tensegrity_roll.tools.robustness import LENGTH_QUANTUM, NOMINAL, Sweep, draw, execute, select

ROOT = Path(__file__).resolve().parent.parent


def test_draws_stay_in_the_sweep_and_the_limits(six_rod):
    policy = load_shipped_library(six_rod).policies[0]
    rng = np.random.default_rng(1)
    for _ in range(20):
        trial = draw(six_rod, policy, Sweep(), rng)
        command = np.array(trial.command)
        assert np.all(command >= six_rod.d_min - 1e-12) and np.all(command <= six_rod.d_max + 1e-12)
        assert np.allclose(np.round(command / LENGTH_QUANTUM) * LENGTH_QUANTUM, command, atol=1e-12)
        assert 0.6 <= trial.fraction <= 1.0 and 0.3 <= trial.friction <= 1.2 and 1.0 <= trial.damping <= 10.0
        assert np.all(np.abs(np.array(trial.stiffness_scale) - 1) <= 0.1)
    nominal = draw(six_rod, policy, NOMINAL, rng)
    assert np.allclose(nominal.command, np.round(np.array(policy.lengths) / LENGTH_QUANTUM) * LENGTH_QUANTUM)


def test_a_nominal_oc_step_lands_as_planned(six_rod):
    policies, _ = select(six_rod, None, ["OC"])
    policy = policies[0]
    result = execute(six_rod, policy, draw(six_rod, policy, NOMINAL, np.random.default_rng(0)), "strike")
    assert result["outcome"] == "success" and result["face"] == policy.landing
    assert result["events"]["tip"] < result["released_at"]


def test_cli_table_json_and_bad_policy(tmp_path):
    command = [sys.executable, "-m", "tensegrity_roll.onboard", "robustness", "six-rod", "--policy", "4",
               "--trials", "2", "--workers", "1", "--json", "--out", str(tmp_path)]  # fmt: skip
    process = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr
    report = json.loads(process.stdout)
    (row,) = report["policies"]
    assert row["policy"] == 4 and row["trials"] == 2
    assert report["releases"] == [row["release"]]  # the moment the trials ran with, the policy's own or not
    rates = [row[f"{k}_rate"] for k in ("success", "over_roll", "wrong_edge", "no_tip", "unsettled")]
    assert abs(sum(rates) - 1.0) < 1e-9
    assert Path(report["png"]).stat().st_size > 1000
    assert len(json.loads(Path(report["results_file"]).read_text())["results"]) == 2
    bad = subprocess.run([*command[:5], "--policy", "99"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "not a policy index" in bad.stderr and "Traceback" not in bad.stderr
