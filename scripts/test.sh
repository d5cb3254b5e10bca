#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the whole test suite with ctest: unit tests (cmocka), 2-rank MPI
# tests against brute force, whole runs against the exact profile, bad input, restart, valgrind.
# In CI (CI=true), or with HBSPH_TEST_SANITIZE=1, warnings are errors and the suite also runs in an
# AddressSanitizer + UndefinedBehaviorSanitizer build (build-asan/).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
bash scripts/setup.sh
source scripts/mpi_env.sh
ctest --test-dir build --output-on-failure -j 2 "$@"
if [ "${CI:-}" = "true" ] || [ "${HBSPH_TEST_SANITIZE:-0}" = "1" ]; then
  BUILD_DIR=build-asan HBSPH_SANITIZE=ON bash scripts/setup.sh
  # LeakSanitizer is off: Open MPI's components keep allocations until exit (not ours); leaks of hbsph's
  # own code are checked by valgrind (tests valgrind_*). The sanitizer run leaves those and the study
  # smoke run (the Python drivers, already run above) out.
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  ctest --test-dir build-asan --output-on-failure -j 2 -LE "memcheck|study" "$@"
fi
