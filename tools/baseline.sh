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
data=../shared/data/problems/mbm/panda
mkdir -p "$out"
sets=()
if [ -d "$data" ]; then
  for s in bookshelf_small bookshelf_tall bookshelf_thin box cage table_pick; do
    "$bin/fabrics-mbm-import" --scene-dir "$data/${s}_panda" --out "$out/mbm_${s}.json" >/dev/null
    sets+=("mbm_${s}")
  done
else
  echo "baseline: $data not found: MotionBenchMaker scenes skipped" >&2
fi
for f in forest shelves flying flying-moving; do
  "$bin/fabrics-scenes" --family "$f" --count 100 --seed 1 --out "$out/$f.json" >/dev/null
  sets+=("$f")
done
echo "| problem set | problems | success (keypoint < 0.08 m) | success (1 cm / 15°) | collision (world / self) | final position error (median / p90) | final orientation error (median / p90) | reaction time | time to goal | path length | peak jerk |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for s in "${sets[@]}"; do
  "$bin/fabrics-eval" --problems "$out/$s.json" --jobs "$jobs" --quiet --json "$out/$s.result.json" \
    --records "$out/$s.records.jsonl" --row "$s"
done
