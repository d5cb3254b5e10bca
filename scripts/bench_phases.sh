#!/usr/bin/env bash
# Time split by phase of the HB Poiseuille benchmark at 81 rows, for a fixed number of steps (no steady
# stop), on 1 and 2 ranks, with explicit and implicit viscosity: particle-steps per second, the hbsph
# events of -log_view (NeighbourSearch, HaloUpdate, EOSWallPressure, ..., ViscSolve, Output), nonlinear
# and linear iterations per step, and the parallel efficiency T1 / (2 T2).
#   scripts/bench_phases.sh [build-dir]     (default build-study/; built if hbsph is missing)
# Environment: NY (81), LX (periodic length in m; default the scene's 12 dx), MAX_STEPS (200), RANKS ("1 2"),
#   SCHEMES ("explicit implicit"), OUT (results/bench_phases), EXTRA (more hbsph options, e.g. "-visc_solver picard").
# 1e5 particles at 81 rows (1,150 columns), for the parallel efficiency at scale:
#   LX=7.1875 MAX_STEPS=40 OUT=results/bench_phases_1e5 bash scripts/bench_phases.sh
# 3D (the channel periodic in x and z): DIM=3 NY=21 LX=1.6 (100,000 particles; default lx 12 dx).
# First this core's limits (build/tests/bench_core: flop rate, triad bandwidth, gathers, square roots,
# OUT/core.txt); the tables then give each phase's time per step, particle-steps/s and pairs/s per core and
# its estimated share of those limits (scripts/study_lib.py pair_costs), and the output ends with one line
# per phase, `<phase> particle_steps_per_s_per_core <N>`, from the runs on the fewest ranks.
# Writes OUT/<scheme>_np<N>/ (the runs), OUT/<scheme>_np<N>.log_view.txt, OUT/core.txt, OUT/phases.md and
# phases.csv. Run it alone: the timings mean something only when nothing else runs on the cores.
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH_BUILD=${1:-build-study}
source scripts/bench_env.sh
NY=${NY:-81}
MAX_STEPS=${MAX_STEPS:-200}
RANKS=${RANKS:-"1 2"}
SCHEMES=${SCHEMES:-"explicit implicit"}
OUT=${OUT:-results/bench_phases}
EXTRA=${EXTRA:-}
if [ -n "${LX:-}" ]; then EXTRA="-lx $LX $EXTRA"; fi
if [ -n "${DIM:-}" ]; then EXTRA="-dim $DIM $EXTRA"; fi
mkdir -p "$OUT"
[ -x "$BUILD/tests/bench_core" ] || cmake --build "$BUILD" -j2 --target bench_core >/dev/null
"$BUILD/tests/bench_core" > "$OUT/core.txt"
cut -d" " -f1-3 /proc/loadavg > "$OUT/load.txt"
for scheme in $SCHEMES; do
  for np in $RANKS; do
    dir="$OUT/${scheme}_np${np}"
    rm -rf "$dir" "$dir.log_view.txt"
    echo "bench_phases: $scheme viscosity, $np rank(s), ny $NY, $MAX_STEPS steps" >&2
    # shellcheck disable=SC2086 # flag lists
    mpiexec $HBSPH_MPIEXEC_FLAGS -n "$np" "$BUILD/hbsph" -options_file inputs/poiseuille.opts -operators "$OPERATORS" -ny "$NY" \
      -viscous_scheme "$scheme" -max_steps "$MAX_STEPS" -steady_tol 0 -progress_interval 0 $EXTRA \
      -output_dir "$dir" -log_view ":$dir.log_view.txt" > "$dir.stdout.txt" 2>&1 \
      || echo "bench_phases: the $scheme run on $np rank(s) exited non-zero (see $dir.stdout.txt)" >&2
  done
done
/usr/bin/python3 scripts/study_phases.py "$OUT"
