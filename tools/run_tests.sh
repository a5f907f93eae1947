#!/usr/bin/env bash
# The README's test command: installs what is missing, builds every test and runs them with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh --optional chromium  # chromium: the viewer's browser test (skipped without it)
cmake --workflow --preset test
