# Sourced by the benchmark scripts (from the repository root): the Open MPI settings and an hbsph binary in
# BUILD (the script's first argument, default build-study/), built in Release if it is missing.
set -euo pipefail
source scripts/mpi_env.sh
BUILD=${BENCH_BUILD:-build-study}
if [ ! -x "$BUILD/hbsph" ]; then
  cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD" -j2 --target hbsph >/dev/null
fi
