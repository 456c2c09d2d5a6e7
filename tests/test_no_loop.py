"""The controller never repeats a failing step: a step that does not tip is counted, logged as
STEP_FAILED, replanned with a larger margin; the same policy never runs three times in a row."""

from __future__ import annotations

from pathlib import Path

from tensegrity_roll.onboard.app.bench import run_bench
from tensegrity_roll.onboard.app.scene import load_scene
from tensegrity_roll.onboard.autonomy.runlog import read_log
from tensegrity_roll.onboard.physics import stability
from tensegrity_roll.policies.library import PolicyLibrary
from tensegrity_roll.policies.policy import Policy

ROOT = Path(__file__).resolve().parent.parent


def _commands(log: Path) -> list[tuple]:
    return [(tuple(e["base"]), tuple(e["axis"]), e["method"], e["heuristic"]) for e in read_log(log)
            if e["event"] == "command" and "step" in e]  # fmt: skip


def _never_three_in_a_row(commands: list[tuple]) -> bool:
    return all(len({*commands[k : k + 3]}) > 1 for k in range(len(commands) - 2))


def test_a_policy_that_does_not_tip_is_replanned_not_repeated(tmp_path, six_rod):
    """A library whose CO policy is the neutral (it claims h < 0 and a measured landing, so the
    lookup ranks it first; it never tips): every CO step fails once, then the onboard recompute
    (bypassing that policy) makes it."""
    table = stability.step_table(six_rod)
    row = int(stability.step_choice(six_rod, "CO").rows[0])
    lie = Policy.create(six_rod, step_type="CO", base=int(table.base[row]), axis=(int(table.a[row]), int(table.b[row])),
                        landing=int(table.neighbour[row]), lengths=six_rod.d_neutral, heuristic=-0.05, energy=0.0,
                        method="untrue", robust_heuristic=-1.0, dynamic_success=1.0)  # fmt: skip
    atlas = tmp_path / "untrue.yaml"
    PolicyLibrary(six_rod, [lie]).save(atlas)
    result = run_bench(load_scene(), "sim", 4, tmp_path, atlas=[atlas])
    summary, commands = result.summary, _commands(result.log)
    failed = [f for f in summary["failures"] if f["kind"] == "step_failed"]
    assert failed and all(f["why"] == "no tip" and f["next"] == "replan with a larger margin" for f in failed)
    assert summary["failed_steps"] == len(failed) and summary["steps_completed"] >= 2
    after = [commands[k + 1] for k, c in enumerate(commands[:-1]) if c[2] == "untrue"]
    assert after and all(c[2] == "recompute" for c in after)  # replanned: not the failing policy again
    assert _never_three_in_a_row(commands)


def test_the_break_off_axis_scene_does_not_loop(tmp_path):
    result = run_bench(load_scene(ROOT / "onboard/app/scenes/six-rod-break-off-axis.yaml"), "sim", None, tmp_path)
    summary = result.summary
    assert summary["broken"] == ["0-4"] and summary["tip_cycles_cut"] == 0
    assert summary["steps_completed"] >= 8 and summary["outcome"] == "steps done"
    assert _never_three_in_a_row(_commands(result.log))


def test_no_step_is_proven_only_when_the_search_exhausted_its_space(six_rod):
    from tensegrity_roll.onboard.autonomy.planner import PlanResult, RecomputeRecord
    from tensegrity_roll.onboard.search.recompute import NOT_FEASIBLE, Recomputed

    def attempt(search_status: str) -> RecomputeRecord:
        policy = Policy.create(six_rod, step_type="CO", base=0, axis=six_rod.faces[0].nodes[:2], landing=-1,
                               lengths=six_rod.d_neutral, heuristic=0.01, energy=0.0, method="recompute",
                               settings={"search_status": search_status})  # fmt: skip
        return RecomputeRecord("CO", 0, policy.axis, Recomputed(NOT_FEASIBLE, policy, 10, 0.1))

    assert PlanResult(None, recomputes=[attempt("exhausted")]).proven
    assert not PlanResult(None, recomputes=[attempt("exhausted"), attempt("time")]).proven
