"""One result language: every result says ok, a status code from the table, and a message."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.core.results import CODES
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search
from tensegrity_roll.onboard.search.recompute import LABELS, recompute
from tensegrity_roll.policies.library import load_shipped_library
from tensegrity_roll.policies.verify import verify_policy

ROOT = Path(__file__).resolve().parent.parent


def test_the_table_is_well_formed():
    assert all(name == code.name and code.message and name.isidentifier() for name, code in CODES.items())
    assert set(LABELS) <= set(CODES)


def test_relaxation_speaks_the_table(six_rod):
    result = relax(six_rod, np.array([six_rod.d_neutral, np.full(six_rod.n_cables, six_rod.d_max[0])]))
    assert all(s in CODES for s in result.status) and list(result.ok) == [CODES[s].ok for s in result.status]
    assert result.ok[0] and result.message[0] == CODES["converged"].message


def test_search_and_verification_speak_the_table(six_rod):
    choice = stability.step_choice(six_rod, "CO")
    found = greedy_search(six_rod, choice, GreedySettings())
    starved = greedy_search(six_rod, choice, GreedySettings(max_evaluations=2))
    assert found.ok and found.status == "found" and not starved.ok and starved.status == "evaluations"
    assert starved.message.startswith(CODES["evaluations"].message)
    policy = load_shipped_library(six_rod).policies[0]
    good = verify_policy(six_rod, policy)
    neutral = verify_policy(six_rod, dataclasses.replace(policy, lengths=tuple(six_rod.d_neutral)))
    assert good.ok and good.status == "verified" and good.relaxation == "converged"
    assert not neutral.ok and neutral.status == "does_not_tip" and "does not tip" in neutral.message


def test_recompute_codes_keep_the_printed_words(six_rod):
    face = stability.face_index(six_rod, [0, 4, 8])
    outcome = recompute(six_rod, None, step_type="CO", base=face, edge=(0, 8), broken=[six_rod.cable_index(0, 4)],
                        max_evaluations=5, alternatives=False)  # fmt: skip
    assert outcome.status == "not_feasible" and not outcome.ok and outcome.label == "not feasible within budget"
    assert outcome.policy.status == "not feasible within budget"  # the policy record keeps its words
    argv = ["recompute", "six-rod", "--broken", "0-4", "--base", "0,4,8", "--axis", "0-8", "--max-evaluations", "5",
            "--json"]  # fmt: skip
    process = subprocess.run([sys.executable, "-m", "tensegrity_roll.onboard", *argv], cwd=ROOT, capture_output=True,
                             text=True, timeout=300)  # fmt: skip
    data = json.loads(process.stdout)
    assert data["code"] in CODES and data["ok"] == CODES[data["code"]].ok and data["message"]
    assert data["status"] == LABELS[data["code"]] == "not feasible within budget" and process.returncode == 1
