#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the whole test suite with ctest (unit tests, 2-rank tests, runs).
# In CI (CI=true) warnings are errors and the sanitizer build's tests run too.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
bash scripts/setup.sh
source scripts/mpi_env.sh
ctest --test-dir build --output-on-failure -j 2 "$@"
