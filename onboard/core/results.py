"""One result language: every status code the package reports, with its success flag and message.

Each result type — `Equilibrium` (relaxation), `GreedyResult` (search), `Recomputed` (onboard
recompute), `PolicyCheck` (verification), `CheckResult`-like records — says how it went the same
way, as scipy's `OptimizeResult` does: `ok` (it worked), `status` (a code from `CODES`) and
`message` (the code's sentence, with the result's own detail when it has one). Codes are short
snake_case words, stable in JSON; the sentence is for people.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Code:
    name: str  # the status code, as written in JSON
    ok: bool  # the result can be used
    message: str  # one sentence for people


CODES: dict[str, Code] = {code.name: code for code in (
    # relaxation (onboard.physics.relax)
    Code("converged", True, "a prestressed, rigid equilibrium within the force tolerance"),
    Code("cap", False, "the iteration cap was reached before the force tolerance"),
    Code("slack", False, "every cable went slack: no prestressed equilibrium"),
    Code("mechanism", False, "the equilibrium is not rigid: a mechanism"),
    Code("diverged", False, "the relaxation diverged"),
    # search (onboard.search.greedy)
    Code("found", True, "a policy meeting the goal was found"),
    Code("evaluations", False, "the evaluation budget ran out before the goal was met"),
    Code("time", False, "the time budget ran out before the goal was met"),
    Code("exhausted", False, "every reachable actuation was tried without meeting the goal"),
    # onboard recompute (onboard.search.recompute); no_prestress also the search's (its root)
    Code("cached", True, "a verified policy for this failure set was in the library"),
    Code("not_feasible", False, "not feasible within budget"),
    Code("no_prestress", False, "no prestress: no prestressed, rigid equilibrium to search from"),
    # policy verification (policies.verify)
    Code("verified", True, "the policy tips the robot over its edge onto the planned polygon kind"),
    Code("relaxation_failed", False, "the policy's shape did not relax to an equilibrium"),
    Code("not_resting", False, "the base rests on its other facet: the rotation edge is not on the ground"),
    Code("does_not_tip", False, "h > 0: the robot does not tip"),
    Code("wrong_landing", False, "the robot lands on another polygon kind than planned"),
)}  # fmt: skip


def code(name: str) -> Code:
    """The table's entry for `name` (a KeyError names an unknown code: a programming error)."""
    return CODES[name]


def message(name: str, detail: str = "") -> str:
    """The code's sentence, followed by `detail` when there is one."""
    return f"{CODES[name].message}: {detail}" if detail else CODES[name].message
