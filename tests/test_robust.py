"""Robust evaluation (perturbed models in one batch) and the searches' margin and robust objective."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from tensegrity_roll.hal.wire import can_protocol
from tensegrity_roll.onboard.physics import robust, stability
from tensegrity_roll.onboard.physics.relax import relax
from tensegrity_roll.onboard.search.greedy import GreedySettings, greedy_search

NO_ERROR = robust.ModelError(stiffness=0, rod_length=0, node_mass=0, payload_offset=0, actuator=0, wire_step=0,
                             samples=4)  # fmt: skip


def test_the_quantisation_step_is_the_wires():
    assert robust.WIRE_STEP == can_protocol.LENGTH_LSB
    assert np.allclose(robust.quantise(np.array([0.123456]), robust.WIRE_STEP), 0.12346)


def _step(structure, result):
    return stability.StepChoice(np.array([result.row]), "CO", "open")


def test_without_model_error_every_sample_is_the_nominal(six_rod):
    found = greedy_search(six_rod, stability.step_choice(six_rod, "CO"))
    nominal = relax(six_rod, found.lengths)
    h = robust.robust_heuristic(six_rod, nominal, _step(six_rod, found), NO_ERROR)
    assert np.allclose(h.samples, h.nominal[0], atol=2e-6)
    assert abs(h.nominal[0] - found.heuristic) < 1e-5


def test_model_error_spreads_h_and_the_robust_h_is_the_worst(six_rod):
    found = greedy_search(six_rod, stability.step_choice(six_rod, "CO"))
    nominal = relax(six_rod, found.lengths)
    h = robust.robust_heuristic(six_rod, nominal, _step(six_rod, found), robust.ModelError())
    assert np.all(np.isfinite(h.samples)) and h.samples.std() > 1e-4
    assert h.robust[0] == max(h.samples.max(), h.nominal[0])
    # the same models every time: the evaluation is reproducible
    again = robust.robust_heuristic(six_rod, nominal, _step(six_rod, found), robust.ModelError())
    assert np.array_equal(h.samples, again.samples)


def test_a_robust_greedy_search_keeps_its_margin_where_the_plain_one_does_not(six_rod):
    choice = stability.step_choice(six_rod, "CO")
    error = robust.ModelError()
    plain = greedy_search(six_rod, choice, GreedySettings(robust=None))
    plain_robust = robust.robust_heuristic(six_rod, plain.equilibrium, _step(six_rod, plain), error).robust[0]
    margin = 0.004  # m: more than the plain pick keeps under the errors (−0.0031 m measured)
    assert plain_robust > -margin  # the plain pick does not keep it
    careful = greedy_search(six_rod, choice, GreedySettings(robust=error, margin=margin))
    assert careful.status == "found" and careful.meets_margin
    assert careful.robust_heuristic <= -margin
    assert careful.heuristic <= careful.robust_heuristic  # the worst case includes the nominal


def test_policy_check_reports_robust_h_under_the_dynamic_sweeps_errors():
    """The sweep's errors (partial deformation included) find the shipped OC steps robust and the
    OO ones not — as `tensegrity robustness` measured (docs/results/robust-steps.md)."""

    def check(step: str) -> dict:
        command = [sys.executable, "-m", "tensegrity_roll.onboard", "policy", "check", "six-rod", "--step", step,
                   "--sweep", "--json"]  # fmt: skip
        process = subprocess.run(command, capture_output=True, text=True, timeout=120)
        assert process.returncode == 0, process.stderr
        return json.loads(process.stdout)

    oc, oo = check("OC"), check("OO")
    assert oc["failed"] == 0 and oc["robust"] == len(oc["steps"]) == 24
    assert oo["failed"] == 0 and oo["robust"] == 0 and all(s["robust_heuristic"] > 0 for s in oo["steps"])
