#!/bin/bash
# The cost of the viscous operator options (docs/OPERATORS.md), counted as instructions under callgrind
# (repeatable on a shared machine): one rank, the benchmark at NY rows (default 11) for STEPS steps (default
# 40), each operator set; prints the instructions per step, the residual evaluations per step and the
# instructions per viscous residual, and the ratios to the paper's operators.
#   bash scripts/bench_operators.sh            (BENCH_BUILD=build to use build/)
source scripts/bench_env.sh
NY=${NY:-11}
STEPS=${STEPS:-40}
OUT=${OUT:-results/bench_operators}
mkdir -p "$OUT"
declare -A OPTS=([paper]="-operators paper" [accurate]="-operators accurate"
  [deconvolved]="-operators accurate -shear_gradient deconvolved" [consistent]="-operators accurate -visc_operator consistent")
printf "%-12s %14s %10s %12s %14s %8s\n" operators "instr/step" "res/step" "instr/res" "visc instr/res" "ratio"
base=""
for k in paper accurate deconvolved consistent; do
  rm -rf "$OUT/$k"
  valgrind --tool=callgrind --callgrind-out-file="$OUT/$k.callgrind" "$BUILD/hbsph" -options_file inputs/poiseuille.opts \
    -ny "$NY" ${OPTS[$k]} -max_steps "$STEPS" -progress_interval 0 -output_dir "$OUT/$k" > "$OUT/$k.log" 2>&1
  total=$(callgrind_annotate "$OUT/$k.callgrind" | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}')
  line=$(callgrind_annotate --tree=calling "$OUT/$k.callgrind" | grep -A3 '\* .*FormFunction' | grep 'HbsphComputeViscousAcceleration' | head -1)
  visc=$(echo "$line" | awk '{gsub(",", "", $1); print $1}')
  nres=$(echo "$line" | sed -E 's/.*\(([0-9]+)x\).*/\1/')
  [ -z "$base" ] && base=$total
  awk -v k="$k" -v t="$total" -v s="$STEPS" -v n="$nres" -v v="$visc" -v b="$base" \
    'BEGIN { printf "%-12s %14.4g %10.2f %12.4g %14.4g %8.2f\n", k, t / s, n / s, t / n, v / n, t / b }'
done
