"""Accuracy study behind the integrator's default tolerances (issue 17): every shipped scenario run at a
ladder of (rtol, atol) pairs against a converged reference, judged by ``auvctl.analysis.accuracy.AccuracyRule``.

    .venv/bin/python bench/accuracy.py --write-reference tests/data/accuracy_reference.json   # ~15 minutes
    .venv/bin/python bench/accuracy.py --reference tests/data/accuracy_reference.json         # ~2 minutes
    .venv/bin/python bench/accuracy.py scenarios/paper_case2.yaml --tolerances 1e-5:1e-3 1e-6:1e-8
    .venv/bin/python bench/accuracy.py --reference tests/data/accuracy_reference.json --set integrator.jacobian_age=20

The reference is rosenbrock at rtol = 1e-9, atol = 1e-11, checked against rtol = 1e-8, atol = 1e-10 (the
table's "reference" row: how far apart they are, the reference's own error, which must be under a tenth of
the bound); ``--reference FILE`` reuses the references' metrics stored by ``--write-reference``. Prints a
markdown table (results/accuracy/README.md holds the committed one) and the pairs that meet the rule on every
scenario, cheapest (fewest steps over all scenarios) first. ``--set KEY=VALUE`` (repeatable) applies to the
ladder's runs, not to the references: the ladder of another integrator setting against the same references.
A rung sets rtol and atol; a scenario's own controller_rtol, controller_atol stay (the scenario as shipped at
that rung); the references override them (``EVERY_STATE``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import auvctl  # noqa: E402
from auvctl.analysis.accuracy import AccuracyRule  # noqa: E402
from auvctl.analysis.metrics import compute_metrics  # noqa: E402
from auvctl.core import strict_json  # noqa: E402

# Scenarios held to other bounds than the rule's defaults, and why (written into the reference file).
STATED = {
    "remus_case2": AccuracyRule(rel_tol=0.1, why=(
        "the REMUS's rudder is saturated 99 % of the run and its metrics are that sensitive to integration error: "
        "they move 0.2 mm between rtol 1e-8 and 1e-9, but pos_err_final moves 80 mm (5 %) from rtol 1e-6, "
        "atol 1e-8 to the reference, so no affordable tolerance meets 1 mm; held to 10 % against gross changes")),
    "remus_current_noise": AccuracyRule(rel_tol=0.03, why=(
        "noisy measurements drive the stiff observer and the run is that sensitive to integration error: "
        "pos_err_max (75 m) moves 1.6 m (2 %) between rtol 1e-8 and 1e-9, so the reference itself is good to "
        "about 2 %; held to 3 %")),
}
REFERENCE = (1e-9, 1e-11)
CHECK = (1e-8, 1e-10)
# The references solve every state to their tolerances: a scenario's own looser controller tolerances
# (remus_current_noise's controller_rtol, controller_atol) apply to the ladder's runs, never to a reference.
EVERY_STATE = ("integrator.controller_rtol=null", "integrator.controller_atol=null")
LADDER = ("1e-4:1e-4", "1e-5:1e-3", "1e-5:1e-4", "1e-5:1e-5", "1e-5:1e-6", "1e-6:1e-6", "1e-6:1e-8")


def run(path: Path, rtol: float, atol: float, warm: bool = True,
        extra: tuple[str, ...] = ()) -> tuple[auvctl.SimulationResult, float]:
    """A run of the scenario at (rtol, atol) and the ``extra`` overrides: the result and its wall time [s]
    (``warm``: of a second call, after the first compiled the engine or loaded it from the cache)."""
    scenario = auvctl.load_scenario(path, [f"integrator.rtol={rtol}", f"integrator.atol={atol}", *extra])
    if warm:
        auvctl.simulate(scenario)
    start = time.perf_counter()
    result = auvctl.simulate(scenario)
    return result, time.perf_counter() - start


def rule_row(rule: AccuracyRule) -> dict:
    """The rule as stored in the reference file."""
    return {"abs_tol": rule.abs_tol, "rel_tol": rule.rel_tol, "estimate_rel_tol": rule.estimate_rel_tol,
            "why": rule.why}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenarios", nargs="*", type=Path, help="scenario files (default: scenarios/*.yaml)")
    parser.add_argument("--tolerances", nargs="+", default=list(LADDER), metavar="RTOL:ATOL",
                        help="(rtol, atol) pairs to try")
    parser.add_argument("--write-reference", type=Path, metavar="FILE",
                        help="also write the references' metrics to FILE (tests/data/accuracy_reference.json)")
    parser.add_argument("--reference", type=Path, metavar="FILE", help="reuse the references stored in FILE")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="an override for the ladder's runs (repeatable), e.g. integrator.jacobian_age=20")
    args = parser.parse_args()
    paths = args.scenarios or sorted((ROOT / "scenarios").glob("*.yaml"))
    stored = strict_json.loads(args.reference.read_text())["scenarios"] if args.reference else {}
    default_rule = AccuracyRule()
    print(f"rule: {', '.join(default_rule.metrics)} within max({default_rule.abs_tol * 1e3:g} mm, "
          f"{default_rule.rel_tol:g} x reference); {', '.join(default_rule.estimates)} within "
          f"{default_rule.estimate_rel_tol:g} x reference; reference: rtol {REFERENCE[0]:g}, atol {REFERENCE[1]:g}")
    if args.overrides:
        print(f"ladder runs with: {' '.join('--set ' + item for item in args.overrides)}")
    for name, rule in STATED.items():
        print(f"- {name}: position metrics within max({rule.abs_tol * 1e3:g} mm, {rule.rel_tol:g} x reference): "
              f"{rule.why}")
    print("\n| scenario | rtol:atol | wall [s] | steps | worst metric | error | bound | meets |")
    print("|---|---|---|---|---|---|---|---|")
    pairs = {text: tuple(float(v) for v in text.split(":")) for text in args.tolerances}
    passing = dict.fromkeys(pairs, 0)
    steps = dict.fromkeys(pairs, 0)
    references: dict[str, dict] = {}
    for path in paths:
        rule = STATED.get(path.stem, default_rule)
        if path.stem in stored:
            ref_metrics = stored[path.stem]["metrics"]
        else:
            ref, ref_wall = run(path, *REFERENCE, warm=False, extra=EVERY_STATE)
            check, _ = run(path, *CHECK, warm=False, extra=EVERY_STATE)
            if not (ref.ok and check.ok):
                print(f"| {path.stem} | reference failed: {ref.message or check.message} | | | | | | |")
                continue
            ref_metrics = compute_metrics(ref)
            name, err, bound = rule.worst(compute_metrics(check), ref_metrics)
            print(f"| {path.stem} | reference vs {CHECK[0]:g}:{CHECK[1]:g} | {ref_wall:.2f} | {ref.stats['n_steps']} | "
                  f"{name} | {err:.3g} | {bound:.3g} | {'converged' if err <= bound / 10 else 'NOT CONVERGED'} |")
        kept = rule.metrics + rule.estimates
        references[path.stem] = {"rule": rule_row(rule), "metrics": {k: ref_metrics.get(k) for k in kept}}
        for text, (rtol, atol) in pairs.items():
            result, wall = run(path, rtol, atol, extra=tuple(args.overrides))
            if not result.ok:
                print(f"| {path.stem} | {text} | {wall:.3f} | | run failed: {result.message} | | | no |")
                continue
            metrics = compute_metrics(result)
            name, err, bound = rule.worst(metrics, ref_metrics)
            ok = rule.holds(metrics, ref_metrics)
            passing[text] += ok
            steps[text] += result.stats["n_steps"]
            print(f"| {path.stem} | {text} | {wall:.3f} | {result.stats['n_steps']} | {name} | {err:.3g} | "
                  f"{bound:.3g} | {'yes' if ok else 'no'} |")
        sys.stdout.flush()
    if args.write_reference:
        data = {"command": "python bench/accuracy.py --write-reference " + args.write_reference.as_posix(),
                "reference": {"method": "rosenbrock", "rtol": REFERENCE[0], "atol": REFERENCE[1]},
                "scenarios": references}
        args.write_reference.write_text(strict_json.dumps(data, indent=1) + "\n")
    good = sorted((steps[text], text) for text in pairs if passing[text] == len(paths))
    print(f"\nmeeting the rule on all {len(paths)} scenarios, fewest steps first: "
          + (", ".join(f"{text} ({n} steps)" for n, text in good) if good else "none of the pairs"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
