#!/usr/bin/env bash
# The README's test command: installs what is missing, builds every test and runs them with ctest,
# then fuzzes the parsers and the fabric step for 30 s each under ASan + UBSan (tools/fuzz.sh).
# The whole suite under ASan + UBSan is `cmake --workflow --preset sanitize` (about an hour on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh --optional chromium  # chromium: the viewer's browser test (skipped without it)
cmake --workflow --preset test
# The five libFuzzer targets, 30 s each (clang; builds build/fuzz): any crash fails.
tools/fuzz.sh 30
