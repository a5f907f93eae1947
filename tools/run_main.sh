#!/usr/bin/env bash
# The README's main job: installs what is missing, builds in Release, runs the example and the
# benchmarks (medians of 5 repetitions).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh
cmake --workflow --preset release
./build/release/examples/fabric_2link
for b in build/release/bench/bench_*; do
  "$b" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true --benchmark_min_time=0.2
done
