#!/usr/bin/env bash
# A compiler launcher that logs the wall seconds of every translation unit: the compile-time table.
#   cmake --preset test -DCMAKE_CXX_COMPILER_LAUNCHER=$PWD/tools/time_tu.sh
#   TIME_TU_LOG=/tmp/tu.log cmake --build build/test -j2 && sort -rn /tmp/tu.log
src=""
for a in "$@"; do case "$a" in *.cpp | *.cc | *.cxx) src="$a" ;; esac; done
start=$(date +%s.%N)
"$@"
rc=$?
end=$(date +%s.%N)
awk -v s="$start" -v e="$end" -v f="$src" 'BEGIN { printf "%.1f %s\n", e - s, f }' >>"${TIME_TU_LOG:-/tmp/time_tu.log}"
exit $rc
