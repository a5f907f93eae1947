#!/usr/bin/env bash
# Train a policy with the example trainer, then evaluate it against pure fabrics on held-out
# problems of the "wall" family (and, with --mbm, on the MotionBenchMaker Panda scenes when
# ../shared/data is there); prints the markdown table and writes it to OUT/results.md.
#
#   tools/train_eval.sh CONFIG OUT TEST_COUNT [--mbm] [--resume]
#
# Held-out problems come from seeds the training pool never uses (the pool is drawn from the
# config's seed): wall seed 7 (TEST_COUNT problems, the table) and seed 8 (100, the evaluations
# during training). Needs the release build (cmake --workflow --preset release).
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG=$1 OUT=$2 COUNT=$3
shift 3
mbm=0 resume=()
for a in "$@"; do
  case $a in
    --mbm) mbm=1 ;;
    --resume) resume=(--resume) ;;
    *) echo "train_eval.sh: unknown option $a" >&2; exit 2 ;;
  esac
done
B=build/release
mkdir -p "$OUT"
$B/tools/fabrics-scenes --family wall --count "$COUNT" --seed 7 --out "$OUT/wall_test.json"
$B/tools/fabrics-scenes --family wall --count 100 --seed 8 --out "$OUT/wall_val.json"
$B/examples/trainer --config "$CONFIG" --out "$OUT" --eval-problems "$OUT/wall_val.json" "${resume[@]}"
{
  echo "| problems | controller | n | success (keypoint < 0.08 m) | strict (1 cm / 15°) | collision (world / self) | final position error (median / p90) | final orientation error (median / p90) | reaction time | time to goal | path length | peak jerk |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
  eval_row() {  # label file
    $B/tools/fabrics-eval --problems "$2" --sim ideal --jobs 2 --quiet --row "$1 | fabrics"
    $B/tools/fabrics-eval --problems "$2" --sim ideal --jobs 2 --quiet --row "$1 | policy + fabrics" --policy "$OUT/policy.safetensors"
  }
  eval_row "wall ($COUNT held-out)" "$OUT/wall_test.json"
  MBM=../shared/data/problems/mbm/panda
  if [[ $mbm == 1 && -d "$MBM" ]]; then
    for scene in bookshelf_small_panda bookshelf_tall_panda bookshelf_thin_panda box_panda cage_panda table_pick_panda; do
      [[ -d "$MBM/$scene" ]] || continue
      $B/tools/fabrics-mbm-import --scene-dir "$MBM/$scene" --out "$OUT/$scene.json" > /dev/null
      eval_row "MBM ${scene%_panda}" "$OUT/$scene.json"
    done
  fi
} | tee "$OUT/results.md"
