#!/usr/bin/env bash
# The trainer's demonstration (README "The trainer"): the "wall" family, where pure fabrics stall
# against a wall between start and goal. Trains examples/trainer/configs/wall_demo.json (under 60
# minutes on 2 cores), then evaluates the policy and pure fabrics on 200 held-out wall problems and
# on the MotionBenchMaker Panda scenes. Needs the release build (tools/run_main.sh builds it).
# Output in build/demo: log.csv, curve.svg, policy.safetensors, results.md. --resume continues.
set -euo pipefail
cd "$(dirname "$0")/.."
exec tools/train_eval.sh examples/trainer/configs/wall_demo.json build/demo 200 --mbm "$@"
