#!/usr/bin/env bash
# Pure-fabrics baseline of the README: imports every MotionBenchMaker Panda scene from
# ../shared/data, generates 100-problem sets of each procedural family (seed 1), runs fabrics-eval
# (simulator in the loop) on each and prints one markdown table. Needs the Release build
# (cmake --workflow --preset release; FABRICS_BUILD=build/test uses another build folder).
# Usage: tools/baseline.sh [JOBS]
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${1:-2}
build=${FABRICS_BUILD:-build/release}
bin=$build/tools
out=$build/baseline
mapfile -t sets < <(tools/problem_sets.sh "$bin" "$out")
echo "| problem set | problems | success (keypoint < 0.08 m) | success (1 cm / 15°) | collision (world / self) | final position error (median / p90) | final orientation error (median / p90) | reaction time | time to goal | path length | peak jerk |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for s in "${sets[@]}"; do
  "$bin/fabrics-eval" --problems "$out/$s.json" --jobs "$jobs" --quiet --json "$out/$s.result.json" \
    --records "$out/$s.records.jsonl" --row "$s"
done
