#!/usr/bin/env bash
# Memory per particle: the maximum process memory PETSc reports (-memory_view) for the benchmark at 81 rows
# on 1 rank at two sizes (LX1, LX2: the periodic length, so 87 rows x LX/dx columns), explicit and implicit
# viscosity, a few steps each; bytes per particle = (M2 - M1) / (N2 - N1), which removes the fixed cost
# (libraries, MPI, PETSc's own tables). The output ends with one line per scheme:
# "<scheme> bytes_per_particle <N>" (scheme explicit or implicit).
#   scripts/bench_memory.sh [build-dir]     (default build-study/; built if hbsph is missing)
# Environment: NY (81), LX1 (0.6125: 98 columns, 8,526 particles), LX2 (1.8375: 294 columns, 25,578),
#   STEPS (20), OUT (results/bench_memory).
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH_BUILD=${1:-build-study}
source scripts/bench_env.sh
NY=${NY:-81}
LX1=${LX1:-0.6125}
LX2=${LX2:-1.8375}
STEPS=${STEPS:-20}
OUT=${OUT:-results/bench_memory}
mkdir -p "$OUT"
exec > >(tee "$OUT/memory.md") # the table also goes to OUT/memory.md (docs/RESULTS.md includes it)
echo "| scheme | particles at LX1 | max memory (B) | particles at LX2 | max memory (B) | bytes per particle |"
echo "| --- | --- | --- | --- | --- | --- |"
for scheme in explicit implicit; do
  row="| $scheme"
  declare -a n m
  for k in 1 2; do
    lx=$([ "$k" = 1 ] && echo "$LX1" || echo "$LX2")
    dir="$OUT/${scheme}_lx$k"
    rm -rf "$dir"
    # shellcheck disable=SC2086 # flag lists
    mpiexec $HBSPH_MPIEXEC_FLAGS -n 1 "$BUILD/hbsph" -options_file inputs/poiseuille.opts -operators "$OPERATORS" -ny "$NY" -lx "$lx" \
      -viscous_scheme "$scheme" -max_steps "$STEPS" -steady_tol 0 -progress_interval 0 -output_interval 0 \
      -output_dir "$dir" -memory_view > "$dir.stdout.txt" 2>&1
    n[$k]=$(/usr/bin/python3 -c "import json; print(json.load(open('$dir/summary.json'))['n_total'])")
    m[$k]=$(awk '/Maximum \(over computational time\) process memory/ {print $8}' "$dir.stdout.txt")
    row="$row | ${n[$k]} | ${m[$k]}"
  done
  bpp=$(/usr/bin/python3 -c "print(f'{(${m[2]} - ${m[1]}) / (${n[2]} - ${n[1]}):.0f}')")
  echo "$row | $bpp |"
  bpp_lines="${bpp_lines:-}$scheme bytes_per_particle $bpp"$'\n'
done
# one machine-readable line per scheme, last: "<scheme> bytes_per_particle <N>"
printf '\n%s' "$bpp_lines" # (after an empty line, which ends the table)
