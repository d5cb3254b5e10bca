#!/usr/bin/env bash
# Neighbour-search and density-summation throughput (pairs/s/core, particles/s), plus the times of
# HbsphDomainRebuild and of one HbsphHaloUpdate, for 1e5 and 1e6 particles (2D perturbed lattice,
# periodic box, h = 1.5 dx) on 1 and 2 ranks. Usage: scripts/bench_neighbours.sh [build-dir]
# (default build/); REPEAT=n sets the timed repetitions (median and best are reported).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/mpi_env.sh
BUILD=${1:-build}
REPEAT=${REPEAT:-5}
[ -f "$BUILD/CMakeCache.txt" ] || cmake -S . -B "$BUILD" >/dev/null
cmake --build "$BUILD" --target bench_neighbours -j2 >/dev/null
BIN="$BUILD/tests/bench_neighbours"
for n in 100000 1000000; do
  for np in 1 2; do
    # shellcheck disable=SC2086 # HBSPH_MPIEXEC_FLAGS is a list of flags
    mpiexec $HBSPH_MPIEXEC_FLAGS -n "$np" "$BIN" -n "$n" -repeat "$REPEAT"
  done
done
