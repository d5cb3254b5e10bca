# Sourced by the benchmark scripts (from the repository root): the Open MPI settings and an hbsph binary in
# BUILD (the script's first argument, default build-study/), built in Release if it is missing, and the
# operators OPERATORS.
set -euo pipefail
source scripts/mpi_env.sh
BUILD=${BENCH_BUILD:-build-study}
# The viscous operators of the benchmarks that do not choose their own (-operators "$OPERATORS"): paper, those
# of the figures in README.md and docs/RESULTS.md; accurate, the poiseuille scene's default since issue 14
# (2.3-3.2 times the instructions per step).
OPERATORS=${OPERATORS:-paper}
if [ ! -x "$BUILD/hbsph" ]; then
  cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD" -j2 --target hbsph >/dev/null
fi
