#!/usr/bin/env bash
# Regenerates this leaderboard (README.md): the full suite, then its quick tier, for the four built-in
# controllers at their shipped gains and at the equal-budget tuned gains of results/tuned (NAME@tuned).
# Runs go to runs/suite/; the scorecards and the full tier's figures are copied here.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tuned=$here/../../tuned
for tier in full quick; do
    out=runs/suite/auv-track-v1-$tier
    rm -rf "$out"
    auvctl suite run auv-track-v1 --tier "$tier" --controllers neso_backstepping,no_neso,smc,los_pid \
        --tuned "$tuned" --out "$out" || test $? -eq 3
    mkdir -p "$here/$tier"
    cp "$out/scorecard.json" "$out/scorecard.md" "$here/$tier/"
done
rm -rf "$here/full/figures"
cp -r runs/suite/auv-track-v1-full/figures "$here/full/figures"
