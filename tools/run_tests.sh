#!/usr/bin/env bash
# The README's test command: installs what is missing, builds every test executable under ASan + UBSan
# (the test preset's FABRICS_SANITIZE) and runs them with ctest, then fuzzes the parsers and the fabric
# step for 30 s each (tools/fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh --optional chromium  # chromium: the viewer's browser test (skipped without it)
cmake --workflow --preset test
# The five libFuzzer targets, 30 s each (clang; builds build/fuzz): any crash fails.
tools/fuzz.sh 30
