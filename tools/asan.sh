#!/usr/bin/env bash
# The kernel under AddressSanitizer + UBSan.
#  1. the C harnesses in tests/c (known answers, built with -fsanitize);
#  2. the kernel-facing Python tests with a sanitised model library: the
#     sanitiser runtime is preloaded into the interpreter, and build.py
#     compiles with -fsanitize when ABHV_AUTO_ASAN=1 (cached separately).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-python3}

for h in tests/c/run.sh tests/c/run_bvp.sh; do
  if [ -f "$h" ]; then
    echo "asan: $h"
    bash "$h"
  fi
done

asan_rt=$(gcc -print-file-name=libasan.so)
ubsan_rt=$(gcc -print-file-name=libubsan.so)
tests=$(ls tests/test_runner.py tests/test_cases.py tests/test_periodic.py tests/test_bifurcation.py tests/test_bp_loci.py 2>/dev/null || true)
if [ -n "$tests" ]; then
  echo "asan: pytest $tests"
  # Leak checking is off: the interpreter itself keeps allocations alive at exit.
  ABHV_AUTO_ASAN=1 LD_PRELOAD="$asan_rt $ubsan_rt" \
  ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:halt_on_error=1 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    "$PY" -m pytest -q -p no:cacheprovider -m "not slow and not auto07p" $tests
fi
