#!/usr/bin/env bash
# A CI gate for a controller change, the kind of step a user puts in their pipeline:
#   1. simulate the scenario with the candidate controller (its log is kept as an artefact),
#   2. fail if an absolute requirement is broken (--fail-if thresholds),
#   3. fail if a metric got worse than the committed baseline by more than MAX_REGRESSION (relative)
#      and ABS_TOLERANCE (absolute): within either, it passes.
#
# Usage:  examples/ci-gate.sh SCENARIO BASELINE.metrics.json [auvctl run options, e.g. --set k=v]
#         examples/ci-gate.sh scenarios/paper_case1.yaml examples/baseline/paper_case1.metrics.json
# Tune:   OUT_DIR (default runs/ci-gate), MAX_RMS [m] (default 3), MAX_SAT (default 0.1),
#         MAX_REGRESSION (default 5%; a plain number is a fraction: 0.05), ABS_TOLERANCE [metric's unit]
#         (default 0: none), AUVCTL (default: the .venv/bin/auvctl of this checkout, the README's set-up;
#         AUVCTL=auvctl where it is installed on the PATH).
# Writes: OUT_DIR/candidate.h5 (the log), candidate.json (run's metrics), junit.xml (every check, for
#         the CI's test report) and summary.md (Markdown; appended to $GITHUB_STEP_SUMMARY when set).
# Exit:   0 pass; 1 a check failed; 2 bad input; 3 the simulation failed; 130 interrupted.
set -euo pipefail

if [ "$#" -lt 2 ]; then
    echo "usage: $0 SCENARIO BASELINE.metrics.json [auvctl run options]" >&2
    exit 2
fi
scenario="$1"
baseline="$2"
shift 2
auvctl="${AUVCTL:-$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/auvctl}"
if ! command -v "$auvctl" > /dev/null; then
    echo "$0: $auvctl: not found; install auvctl as the README says, or set AUVCTL" >&2
    exit 2
fi
out="${OUT_DIR:-runs/ci-gate}"
mkdir -p "$out"

# 1. Simulate; the metrics JSON goes to a file, the log beside it.
"$auvctl" run "$scenario" --out "$out/candidate.h5" --force --json "$@" > "$out/candidate.json"

# 2 and 3 in one report, so that every failure is listed at once (one line each, on stderr);
# on GitHub Actions the summary is added to the job's page, pass or fail.
status=0
"$auvctl" report "$out/candidate.h5" \
    --metrics pos_err_max,pos_err_rms_after,pos_err_final,effort_T,effort_tau_r,sat_frac_tau_r \
    --fail-if "pos_err_rms_after>${MAX_RMS:-3}" \
    --fail-if "sat_frac_tau_r>=${MAX_SAT:-0.1}" \
    --baseline "$baseline" --max-regression "${MAX_REGRESSION:-5%}" --abs-tolerance "${ABS_TOLERANCE:-0}" \
    --junit "$out/junit.xml" --format markdown > "$out/summary.md" || status=$?
if [ -n "${GITHUB_STEP_SUMMARY:-}" ]; then
    cat "$out/summary.md" >> "$GITHUB_STEP_SUMMARY"
fi
exit "$status"
