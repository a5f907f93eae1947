#!/usr/bin/env bash
# Fabric-step figures of two Release builds in one run, on a noisy machine: the portable and native
# bench_controller of BEFORE and AFTER (build folders, e.g. a git worktree's build/release and this
# checkout's) alternate for ROUNDS rounds of 3 repetitions each, with AFTER's bench_robot kinematics
# pass in every round; prints per benchmark the minimum / median over all repetitions in µs.
# Usage: tools/bench_compare.sh BEFORE_BUILD AFTER_BUILD [ROUNDS]   (README "Measured figures")
set -euo pipefail
before=$1 after=$2 rounds=${3:-4}
filter='BM_PandaStep/|BM_UR5eStep|PandaStepParts|PandaComponentUpdate'
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for r in $(seq "$rounds"); do
  for tag in before after; do
    for isa in portable native; do
      dir=$before; [ "$tag" = after ] && dir=$after
      bin=$dir/bench/bench_controller; [ "$isa" = native ] && bin=${bin}_native
      "$bin" --benchmark_filter="$filter" --benchmark_repetitions=3 --benchmark_min_time=0.2 --benchmark_format=json \
        >"$out/${tag}_${isa}_$r.json" 2>/dev/null
    done
  done
  "$after/bench/bench_robot" --benchmark_filter=sphere_kinematics_with_jdot_qdot --benchmark_repetitions=3 \
    --benchmark_min_time=0.2 --benchmark_format=json >"$out/robot_$r.json" 2>/dev/null
done
python3 - "$out" <<'PY'
import collections, glob, json, statistics, sys
v = collections.defaultdict(list)
for f in glob.glob(sys.argv[1] + '/*.json'):
    tag = f.split('/')[-1].rsplit('_', 1)[0]
    for b in json.load(open(f))['benchmarks']:
        if b.get('run_type') == 'iteration':
            v[(b['run_name'], tag)].append(b['real_time'] / 1e3)
tags = ['before_portable', 'after_portable', 'before_native', 'after_native', 'robot']
print('%-40s' % 'µs: min / median', *['%17s' % t for t in tags])
for name in sorted({k[0] for k in v}):
    cells = ['%7.2f / %7.2f' % (min(v[(name, t)]), statistics.median(v[(name, t)])) if (name, t) in v else '%17s' % '-' for t in tags]
    print('%-40s' % name, *cells)
PY
