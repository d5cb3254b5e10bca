#!/usr/bin/env bash
# Two hbsph builds side by side on the same explicit run, interleaved (A, B, A, B, ...) so that the
# machine's drift falls on both: particle-steps per CPU second of the time loop from summary.json
# (n_total x steps / cpu_seconds; the snapshots at the loop's start and end included) and per wall second,
# per run, then the median and the best of each build.
#   scripts/bench_ab.sh BIN_A BIN_B
# Environment: REPS (5), RANKS (1), OPERATORS ("accurate paper"), NY (81), LX (7.1875: 97,750 particles),
#   STEPS (30), EXTRA (more hbsph options), OUT (results/bench_ab).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/mpi_env.sh
[ $# -eq 2 ] || { echo "usage: scripts/bench_ab.sh BIN_A BIN_B" >&2; exit 2; }
A=$1 B=$2
REPS=${REPS:-5} RANKS=${RANKS:-1} OPERATORS=${OPERATORS:-"accurate paper"} NY=${NY:-81} LX=${LX:-7.1875} STEPS=${STEPS:-30}
EXTRA=${EXTRA:-} OUT=${OUT:-results/bench_ab}
mkdir -p "$OUT"
: > "$OUT/runs.txt"
for rep in $(seq 1 "$REPS"); do
  for tag in A B; do
    bin=$A; [ "$tag" = B ] && bin=$B
    for ops in $OPERATORS; do
      dir="$OUT/${tag}_${ops}_$rep"
      rm -rf "$dir"
      # shellcheck disable=SC2086 # flag lists
      mpiexec $HBSPH_MPIEXEC_FLAGS -n "$RANKS" "$bin" -options_file inputs/poiseuille.opts -operators "$ops" -ny "$NY" -lx "$LX" \
        -viscous_scheme explicit -max_steps "$STEPS" -steady_tol 0 -progress_interval 0 $EXTRA -output_dir "$dir" > "$dir.stdout.txt" 2>&1 \
        || { echo "bench_ab: $tag ($bin) $ops exited non-zero (see $dir.stdout.txt)" >&2; continue; }
      /usr/bin/python3 - "$dir/summary.json" "$tag" "$ops" "$rep" >> "$OUT/runs.txt" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
cpu = s["n_total"] * s["steps"] / (s["cpu_seconds"] * s["ranks"])
print(sys.argv[2], sys.argv[3], sys.argv[4], s["n_total"], f"{s['particle_steps_per_second'] / s['ranks']:.4g}", f"{cpu:.4g}")
PY
      tail -1 "$OUT/runs.txt"
    done
  done
done
/usr/bin/python3 - "$OUT/runs.txt" "$A" "$B" <<'PY'
import collections, statistics, sys
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    tag, ops, rep, n, wall, cpu = line.split()
    runs[(ops, tag)].append((float(wall), float(cpu)))
print("| operators | build | runs | per core, CPU time: median (best) | per core, wall: median (best) |")
print("| --- | --- | --- | --- | --- |")
for (ops, tag), v in sorted(runs.items()):
    c, w = [x[1] for x in v], [x[0] for x in v]
    name = sys.argv[2] if tag == "A" else sys.argv[3]
    print(f"| {ops} | {tag}: {name} | {len(v)} | {statistics.median(c):.3g} ({max(c):.3g}) | {statistics.median(w):.3g} ({max(w):.3g}) |")
PY
