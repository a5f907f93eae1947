#!/usr/bin/env bash
# The README's problem sets, written to OUT (imported once, regenerated each time): the six
# MotionBenchMaker Panda scenes from ../shared/data (fabrics-mbm-import; skipped with a warning
# where the data is absent) and 100 problems of each procedural family (fabrics-scenes, seed 1).
# Prints the set names, one per line. Shared by tools/baseline.sh and tools/planners.sh.
# Usage: tools/problem_sets.sh BIN_DIR OUT_DIR
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$1
out=$2
data=../shared/data/problems/mbm/panda
mkdir -p "$out"
if [ -d "$data" ]; then
  for s in bookshelf_small bookshelf_tall bookshelf_thin box cage table_pick; do
    "$bin/fabrics-mbm-import" --scene-dir "$data/${s}_panda" --out "$out/mbm_${s}.json" >/dev/null
    echo "mbm_${s}"
  done
else
  echo "problem_sets: $data not found: MotionBenchMaker scenes skipped" >&2
fi
for f in forest shelves flying flying-moving; do
  "$bin/fabrics-scenes" --family "$f" --count 100 --seed 1 --out "$out/$f.json" >/dev/null
  echo "$f"
done
