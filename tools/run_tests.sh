#!/usr/bin/env bash
# The README's test command: installs what is missing, then
#   1. builds every test (gcc -O2, tests/tools/examples on fabrics::instantiations) and runs them;
#   2. builds every test executable again under ASan + UBSan (clang -O1, the sanitize preset;
#      fabrics::instantiations sanitized with them; the statistical soaks and sweeps run reduced
#      sizes there, test/common.hpp `sized`) and runs them; the same build links the libFuzzer binary;
#   3. fuzzes the parsers and the fabric step for 15 s each under ASan + UBSan (tools/fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
# clang + compiler-rt: the sanitized suite and the fuzzers; chromium: the viewer's browser test (skipped without it)
tools/install_deps.sh clang libclang-rt-14-dev --optional chromium
cmake --workflow --preset test
cmake --workflow --preset sanitize
# The five libFuzzer targets, 15 s each (build/sanitize/test/fabrics_fuzz): any crash fails.
tools/fuzz.sh 15
