#!/usr/bin/env bash
# Weak scaling of the decomposition on this machine: the Poiseuille channel grown with the rank count
# (a fixed number of particles per rank), ranks oversubscribed on the cores, explicit viscosity, a few
# steps. Times mean nothing here (16 ranks on 2 cores); what is measured is what each rank holds and
# sends as the rank count grows:
#   - the cell map's bytes per rank (own + ring cells, ghost targets, directory block) and, for
#     comparison, what the replicated map of the earlier design held on every rank (a 4-byte owner per
#     cell, plus two 8-byte counts per cell during a partition),
#   - the memory allocated through PetscMalloc per rank (everything hbsph and PETSc allocate: particles,
#     lists, halo, cell map; -memory_view -malloc_debug, maximum over the run and the ranks) and the
#     whole process's (which adds the MPI library's per-peer buffers and the binaries); the maximum is
#     rank 0's, which gathers every fluid particle to write profile.csv (the report, not the decomposition),
#   - neighbour ranks, ghosts per rank, and MPI messages per rank per step in the time loop (-log_view),
#     whole-run messages and reductions per rank.
#   scripts/bench_weak_scaling.sh [build-dir]     (default build/)
# Environment: RANKS ("1 2 4 8 16"), DIM (3: the channel periodic in x and z, a 2D decomposition; 2: a
#   long channel), NY (11), PER_RANK (particles per rank, 6000), STEPS (20), PARTITION (sfc),
#   OUT (results/bench_weak_scaling), EXTRA.
# Writes OUT/np<N>/ and OUT/weak_scaling.md; prints the table and one line per rank count:
#   `weak np <N> particles <n> map_bytes_per_rank <b> replicated_map_bytes <b> petscmalloc_per_rank_min <b> petscmalloc_per_rank_max <b>
#    memory_per_rank <b> messages_per_rank_per_step <m>`
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH_BUILD=${1:-build}
source scripts/bench_env.sh
RANKS=${RANKS:-"1 2 4 8 16 32"}
DIM=${DIM:-3}
NY=${NY:-11}
PER_RANK=${PER_RANK:-6000}
STEPS=${STEPS:-20}
PARTITION=${PARTITION:-sfc}
OUT=${OUT:-results/bench_weak_scaling}
EXTRA=${EXTRA:-}
mkdir -p "$OUT"
for np in $RANKS; do
  # channel height 0.5 (inputs/poiseuille.opts), dx = 0.5 / (NY - 1), NY + 4 rows with the wall layers
  lx=$(/usr/bin/python3 -c "import math; dx = 0.5 / ($NY - 1); rows = $NY + 4; n = $PER_RANK * $np / rows; print(round((math.sqrt(n) if $DIM == 3 else n)) * dx)")
  dir="$OUT/np$np"
  rm -rf "$dir"
  echo "bench_weak_scaling: $np rank(s), ${DIM}D, lx $lx" >&2
  # shellcheck disable=SC2086 # flag lists
  mpiexec $HBSPH_MPIEXEC_FLAGS -n "$np" "$BUILD/hbsph" -options_file inputs/poiseuille.opts -operators "$OPERATORS" -dim "$DIM" -ny "$NY" -lx "$lx" \
    -viscous_scheme explicit -partition "$PARTITION" -max_steps "$STEPS" -steady_tol 0 -progress_interval 0 -memory_view -malloc_debug $EXTRA \
    -output_dir "$dir" -log_view ":$dir.log_view.txt" > "$dir.stdout.txt" 2>&1 \
    || echo "bench_weak_scaling: the run on $np rank(s) exited non-zero (see $dir.stdout.txt)" >&2
done
/usr/bin/python3 - "$OUT" "$RANKS" <<'EOF'
import json, os, re, sys
out, ranks = sys.argv[1], [int(r) for r in sys.argv[2].split()]
rows, lines = [], []
for np_ in ranks:
    d = os.path.join(out, f"np{np_}")
    try:
        s = json.load(open(os.path.join(d, "summary.json")))
        so = open(d + ".stdout.txt").read()
        lv = open(d + ".log_view.txt").read()
    except OSError:
        continue
    cells = int(re.search(r"partition of (\d+) cells", so).group(1))
    m = re.search(r"Cell map per rank \(max\): (\d+) own \+ ring cells, (\d+) neighbour rank\(s\), (\d+) bytes", so)
    own_ring, nbr, mapb = int(m.group(1)), int(m.group(2)), int(m.group(3))
    ghosts = int(re.search(r"Halo: (\d+) ghosts", so).group(1))
    mem = float(re.search(r"Maximum \(over computational time\) process memory:\s+total\s+\S+\s+max\s+(\S+)", so).group(1))
    pm = re.search(r"Maximum \(over computational time\) space PetscMalloc\(\)ed:\s+total\s+\S+\s+max\s+(\S+)\s+min\s+(\S+)", so)
    pmal, pmin = (float(pm.group(1)), float(pm.group(2))) if pm else (float("nan"), float("nan"))
    st = re.search(r"^\s*\d+:\s+TimeLoop:\s+\S+\s+\S+%\s+\S+\s+\S+%\s+(\S+)\s+\S+%", lv, re.M)
    msgs_loop = float(st.group(1)) / np_ / s["steps"] if st else float("nan")  # the stage's count is summed over ranks
    mc = re.search(r"^MPI Msg Count:\s+(\S+)", lv, re.M)
    red = re.search(r"^MPI Reductions:\s+(\S+)", lv, re.M)
    repl = 4 * cells + 16 * cells
    rows.append((np_, s["n_total"], cells, own_ring, nbr, mapb, repl, ghosts / np_, (pmin, pmal), mem, msgs_loop,
                 float(mc.group(1)) if mc else float("nan"), float(red.group(1)) if red else float("nan")))
    lines.append(f"weak np {np_} particles {s['n_total']} map_bytes_per_rank {mapb} replicated_map_bytes {repl} "
                 f"petscmalloc_per_rank_min {pmin:.4g} petscmalloc_per_rank_max {pmal:.4g} memory_per_rank {mem:.4g} messages_per_rank_per_step {msgs_loop:.3g}")
hdr = ["ranks", "particles", "cells", "own+ring cells (max/rank)", "neighbour ranks (max)", "cell map B/rank (max)",
       "replicated map B/rank (earlier design)", "ghosts/rank (mean)", "PetscMalloc'd/rank (min / max)", "process memory/rank (max)",
       "messages/rank/step (time loop)", "messages/rank (run, max)", "reductions (run)"]
md = ["| " + " | ".join(hdr) + " |", "| " + " | ".join("---" for _ in hdr) + " |"]
for r in rows:
    md.append("| " + " | ".join([str(r[0]), str(r[1]), str(r[2]), str(r[3]), str(r[4]), str(r[5]), str(r[6]),
                                 f"{r[7]:.0f}", f"{r[8][0] / 2**20:.2f} / {r[8][1] / 2**20:.2f} MiB", f"{r[9] / 2**20:.1f} MiB", f"{r[10]:.1f}", f"{r[11]:.0f}",
                                 f"{r[12]:.0f}"]) + " |")
text = "\n".join(md)
open(os.path.join(out, "weak_scaling.md"), "w").write(text + "\n")
print(text)
print("\n".join(lines))
EOF
