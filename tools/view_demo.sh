#!/usr/bin/env bash
# The viewer screenshots of the README: the first 12 held-out wall problems of the demonstration
# (tools/demo.sh), rolled out by pure fabrics and by the trained policy, merged into one viewer
# (build/view/wall.html), and headless-Chromium screenshots of problem wall-0000 at its end: pure
# fabrics (rollout 0) and policy + fabrics (rollout 12). Usage: tools/view_demo.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build/release}
D=build/view
mkdir -p $D
$B/tools/fabrics-eval --problems build/demo/wall_test.json --limit 12 --sim ideal --record $D/fabrics --quiet >/dev/null
$B/tools/fabrics-eval --problems build/demo/wall_test.json --limit 12 --sim ideal --policy build/demo/policy.safetensors \
    --record $D/policy --quiet >/dev/null
$B/tools/fabrics-view $D/fabrics/rollouts.json $D/policy/rollouts.json --out $D/wall.html \
    --title "wall problems: pure fabrics, then policy + fabrics"
for k in 0 12; do
  chromium --headless --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader --window-size=1000,600 \
      --virtual-time-budget=4000 --screenshot=$D/wall_$k.png "file://$PWD/$D/wall.html?problem=$k&t=1000&paused=1" 2>/dev/null
done
echo "view_demo: $D/wall.html, $D/wall_0.png (pure fabrics), $D/wall_12.png (policy + fabrics)"
