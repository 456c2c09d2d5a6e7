"""`hw conformance`: the protocol conformance suite (hal/conformance) against one board, as a report."""

from __future__ import annotations

import argparse

from tensegrity_roll.hal.conformance.suite import run_suite
from tensegrity_roll.hal.conformance.targets import open_target
from tensegrity_roll.onboard.app.hw.setup import bus_options, setup_from_args


def conformance(args: argparse.Namespace) -> dict:
    """Run every check; {"target", "passed", "checks": [CheckResult.to_dict()]}."""
    if args.emulated and not args.hal and not args.config:
        args.hal = "can"
    setup = setup_from_args(args)
    options = {} if args.emulated else bus_options(setup)
    target = open_target(setup.kind, setup.structure, node=args.node, options=options, emulated=args.emulated)
    try:
        results = run_suite(target.wire, target.pacer, args.step)
    finally:
        target.close()
    return {"target": target.description, "passed": all(r.passed for r in results) and len(results) > 1,
            "checks": [r.to_dict() for r in results]}  # fmt: skip


def table(report: dict) -> str:
    """One line per check (result, expectations met, figures), then every failed expectation."""
    lines = [f"conformance of {report['target']}"]
    width = max(len(check["name"]) for check in report["checks"])
    for check in report["checks"]:
        met = sum(e["ok"] for e in check["expectations"])
        figures = ", ".join(f"{k} {v}" for k, v in check["figures"].items())
        verdict = "pass" if check["passed"] else "FAIL"
        count = f"{met}/{len(check['expectations'])}"
        lines.append(f"  {check['name'].ljust(width)}  {verdict}  {count}  {figures}".rstrip())
        lines += [f"      failed: {e['text']}" for e in check["expectations"] if not e["ok"]]
    lines.append("all checks passed" if report["passed"] else "NOT CONFORMING")
    return "\n".join(lines)
