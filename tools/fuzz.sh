#!/usr/bin/env bash
# Fuzzes the five libFuzzer targets of test/fuzz (URDF, problem-set JSON, MotionBenchMaker YAML,
# PPO checkpoints, the fabric step) for SECONDS each (default 60), two at a time, with clang's
# libFuzzer under ASan + UBSan (the sanitize preset's fabrics_fuzz, built here if missing). Seeds:
# test/fuzz/corpus/<target> (+ tools/models for URDF); new inputs go to build/fuzz/runs/<target>/corpus.
# Any crash fails: its input is printed and left in build/fuzz/runs/<target>/ — copy it into
# test/fuzz/corpus/<target>/ once fixed (the ctest fuzz.replay_<target> tests then replay it in every
# build). The mutation seed is FABRICS_FUZZ_SEED (default 1, so a run is repeatable).
# Usage: tools/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
tools/install_deps.sh clang libclang-rt-14-dev
cmake --preset sanitize >/dev/null
cmake --build --preset fuzz >/dev/null
bin=build/sanitize/test/fabrics_fuzz
out=build/fuzz/runs
rm -rf "$out"
run() {
  local t=$1 extra=() leaks=1
  # urdfdom 3.0.1 leaks its partial model when a file's link tree fails to build ("Failed to build
  # tree: child link ... not found", urdf_parser/src/model.cpp:252) before fabrics sees it; leak
  # checking is off for that target only (test/fuzz/corpus/urdf/regress-urdfdom-leak.urdf).
  [ "$t" = urdf ] && extra=(tools/models) && leaks=0
  mkdir -p "$out/$t/corpus"
  if FABRICS_FUZZ_TARGET=$t ASAN_OPTIONS=detect_leaks=$leaks "$bin" "$out/$t/corpus" "test/fuzz/corpus/$t" "${extra[@]}" \
      -seed="${FABRICS_FUZZ_SEED:-1}" -max_total_time="$secs" -max_len=16384 -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$out/$t/" \
      -print_final_stats=1 >"$out/$t/log.txt" 2>&1; then
    echo "fuzz $t: ok, $(grep -o 'number_of_executed_units: [0-9]*' "$out/$t/log.txt" | grep -o '[0-9]*$') inputs in ${secs} s," \
         "corpus $(ls "$out/$t/corpus" | wc -l) new"
  else
    echo "fuzz $t: FAILED"
    grep -A30 -m1 "ERROR\|==ERROR\|deadly signal\|runtime error" "$out/$t/log.txt" | head -40
    ls "$out/$t"/crash-* "$out/$t"/timeout-* "$out/$t"/oom-* 2>/dev/null || true
    return 1
  fi
}
fail=0
pids=()
for t in urdf problem_set mbm checkpoint fabric; do
  run "$t" & pids+=($!)
  if [ ${#pids[@]} -eq 2 ]; then
    wait "${pids[0]}" || fail=1
    pids=("${pids[1]}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || fail=1; done
exit $fail
