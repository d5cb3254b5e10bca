#!/usr/bin/env bash
# Instructions per pair of each pair loop, counted by valgrind's callgrind on 1 rank: repeatable on a
# loaded machine (a count of work, not a time), so two builds compare exactly.
#   scripts/bench_callgrind.sh [build-dir]     (default build/)
# Environment: DIM (2), NY (41), LX (2; 3D: 0.4), STEPS (20), SCHEME (explicit), OUT (results/bench_callgrind),
#   EXTRA (more hbsph options).
# Writes OUT/callgrind.md; prints `callgrind <function> instructions_per_pair <N>` (inclusive Ir of the function over the time loop
# / (neighbour pairs of its rows x passes)), with the passes of each function, and
# `callgrind step instructions_per_particle_step <N>`.
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH_BUILD=${1:-build}
source scripts/bench_env.sh
DIM=${DIM:-2}
NY=${NY:-41}
if [ "$DIM" = 3 ]; then LX=${LX:-0.4}; else LX=${LX:-2}; fi
STEPS=${STEPS:-20}
SCHEME=${SCHEME:-explicit}
OUT=${OUT:-results/bench_callgrind}
EXTRA=${EXTRA:-}
rm -rf "$OUT"
mkdir -p "$OUT"
# shellcheck disable=SC2086 # flag lists
valgrind --tool=callgrind --callgrind-out-file="$OUT/callgrind.out" --toggle-collect='HbsphSimRun' \
  "$BUILD/hbsph" -options_file inputs/poiseuille.opts -operators "$OPERATORS" -dim "$DIM" -ny "$NY" -lx "$LX" -viscous_scheme "$SCHEME" \
  -max_steps "$STEPS" -steady_tol 0 -progress_interval 0 $EXTRA -output_dir "$OUT/run" > "$OUT/stdout.txt" 2>&1
callgrind_annotate --inclusive=yes --threshold=100 "$OUT/callgrind.out" > "$OUT/annotate.txt"
/usr/bin/python3 - "$OUT" <<'EOF'
import json, re, sys
out = sys.argv[1]
s = json.load(open(f"{out}/run/summary.json"))
ir = {}
for line in open(f"{out}/annotate.txt"):
    m = re.match(r"^\s*([\d,]+)\s+\([^)]*\)\s+\S*:(\w+)", line) or re.match(r"^\s*([\d,]+)\s+\S*:(\w+)", line)
    if m:
        ir.setdefault(m.group(2), int(m.group(1).replace(",", "")))
steps, pf, pa = s["steps"], s["fluid_neighbour_pairs"], s["neighbour_pairs"]
# function, rows (fluid / all / wall), passes over the time loop (None: from the residual count)
loops = [("HbsphNeighboursUpdateKernel", pa, steps), ("HbsphComputePressure", pa - pf, steps),
         ("HbsphComputeDensityGradient", pf, steps), ("HbsphComputeContinuity", pf, steps),
         ("HbsphComputePressureAcceleration", pf, steps), ("HbsphComputeShearRate", pf, steps + 2),
         ("HbsphComputeViscousAcceleration", pf, steps)]
head = f"{s['dim']}D, {s['n_total']} particles, {pf / max(s['n_fluid'], 1):.1f} listed neighbours per fluid particle, {steps} steps ({s['viscous_scheme']})"
lines, md = [], [head, "", "| function | pairs per pass | passes | instructions per listed pair |", "| --- | --- | --- | --- |"]
for fn, pairs, passes in loops:
    if fn in ir and pairs > 0:
        v = ir[fn] / (pairs * passes)
        lines.append(f"callgrind {fn} instructions_per_pair {v:.2f}")
        md.append(f"| {fn} | {pairs} | {passes} | {v:.1f} |")
if "HbsphSimRun" in ir:
    v = ir["HbsphSimRun"] / (s["n_total"] * steps)
    lines.append(f"callgrind step instructions_per_particle_step {v:.1f}")
    md += ["", f"Whole time loop: {v:.0f} instructions per particle-step."]
open(f"{out}/callgrind.md", "w").write("\n".join(md) + "\n")
print("callgrind: " + head)
print("\n".join(lines))
EOF
