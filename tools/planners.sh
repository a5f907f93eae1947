#!/usr/bin/env bash
# The README's planner comparison: on the same problem sets as tools/baseline.sh
# (tools/problem_sets.sh), fabrics-eval rows for pure fabrics, RRT-Connect and AIT* (each path
# time-scaled within the limits) and RRT-Connect + fabric (the fabric following the path), with the
# simulator in the loop; one markdown table. Reaction time is the fabric's step, or the planning
# time. Needs OMPL (libompl-dev) in the build: fabrics-eval --planner says so otherwise.
# Usage: tools/planners.sh [JOBS] [PLANNING_TIME_S] [SET ...]   (FABRICS_BUILD: the build folder,
#        default build/release; SETs: a subset of the sets' names, default all; FABRICS_POLICY: a
#        trainer policy export, e.g. examples/trainer/results/panda_mix/policy.safetensors, adds its
#        "policy + fabrics" row; FABRICS_ROWS=policy prints that row alone)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${1:-2}
T=${2:-1}
shift $(( $# > 2 ? 2 : $# ))
build=${FABRICS_BUILD:-build/release}
bin=$build/tools
out=$build/baseline
mapfile -t sets < <(tools/problem_sets.sh "$bin" "$out")
[ $# -gt 0 ] && sets=("$@")
echo "| problem set | controller | problems | success (keypoint < 0.08 m) | success (1 cm / 15°) | collision (world / self) | final position error (median / p90) | final orientation error (median / p90) | reaction time | time to goal | path length | peak jerk |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for s in "${sets[@]}"; do
  run() { "$bin/fabrics-eval" --problems "$out/$s.json" --jobs "$jobs" --quiet --row "$s | $1" "${@:2}"; }
  if [[ ${FABRICS_ROWS:-all} != policy ]]; then
    run "fabric"
    run "RRT-Connect ${T} s" --planner rrtconnect --planning-time "$T"
    run "AIT* ${T} s" --planner aitstar --planning-time "$T"
    run "RRT-Connect ${T} s + fabric" --planner rrtconnect --planning-time "$T" --follow fabric
  fi
  if [[ -n ${FABRICS_POLICY:-} ]]; then run "policy + fabrics" --policy "$FABRICS_POLICY"; fi
done
