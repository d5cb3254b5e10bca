#!/bin/bash
# The paper's operators against the accurate set (docs/OPERATORS.md, issue 14) on every scene: prints the
# figures of docs/OPERATORS.md "In hbsph". RANKS ranks (default 2), implicit steady runs of inputs/poiseuille.opts (Newton
# preset), the shear-thickening case (G = 20, k = 0.2, tau0 = 1, n = 1.5), the Newtonian start-up transient
# against the series solution, and the Re = 100 cavity at 16 x 16 against Ghia et al. (as ctest
# cavity_ghia_n16). Runs already in OUT are read back (delete OUT to rerun). About 1.5 hours on an idle
# 2-core machine with NY81=1 (81 rows), 20 minutes without.
#   bash scripts/compare_operators.sh     (OUT=results/compare_operators, NY81=1 adds 81 rows, RANKS=1 on a
#                                          loaded machine: 1 and 2 ranks agree to 1e-10, ctest run_ranks2_ny11)
source scripts/bench_env.sh
OUT=${OUT:-results/compare_operators}
RANKS=${RANKS:-2}
mkdir -p "$OUT"
run() {
  local name=$1 opts=$2; shift 2
  [ -f "$OUT/$name/summary.json" ] && return
  nice -n 5 mpiexec -n "$RANKS" "$BUILD/hbsph" -options_file "$opts" -progress_interval 0 -output_interval 0 -output_overwrite \
    -output_dir "$OUT/$name" "$@" > "$OUT/$name.log" 2>&1 || echo "$name failed (see $OUT/$name.log)"
}
B=inputs/poiseuille.opts
C="inputs/cavity.opts -cavity_n 16 -t_final 8 -cavity_average_from 6 -cavity_reference tests/data/ghia1982_re100.csv"
ROWS="11 21 41"
[ "${NY81:-0}" = 1 ] && ROWS="$ROWS 81"
for o in paper accurate; do
  for n in $ROWS; do run hb_${o}_ny$n $B -ny $n -operators $o; done
  for n in 21 41; do run newt_${o}_ny$n $B -ny $n -rheology newtonian -operators $o; done
  run thick_${o}_ny21 $B -ny 21 -dpdx 20 -hb_k 0.2 -hb_tau0 1 -hb_n 1.5 -operators $o
  for T in 0.02 0.1; do run startup_${o}_t$T $B -ny 21 -rheology newtonian -operators $o -t_final $T -steady_tol 0; done
  run startup_${o}_t0.02_dt1e-4 $B -ny 21 -rheology newtonian -operators $o -t_final 0.02 -steady_tol 0 -dt 1e-4
done
for n in $ROWS; do run hb_deconvolved_ny$n $B -ny $n -operators accurate -shear_gradient deconvolved; done
# the cavity: its inputs set Morris walls; the accurate set with its own (quadratic) walls and with Morris walls
run cavity_paper $C -operators paper
run cavity_accurate $C -operators accurate -wall_velocity quadratic
run cavity_accurate_morris $C -operators accurate
/usr/bin/python3 - "$OUT" "$ROWS" <<'PY'
import json, math, os, sys
import numpy as np
out, rows = sys.argv[1], [int(n) for n in sys.argv[2].split()]
def S(name):
    p = os.path.join(out, name, "summary.json")
    return json.load(open(p)) if os.path.exists(p) else None
def fmt(s, k="err_l2_rel"):
    return "-" if s is None else (f"{s[k]:.4g}" + ("" if s.get("steady", True) else " (not steady)"))
print("HB benchmark, relative L2 at steady state:")
print(f"{'operators':10s} " + " ".join(f"{n:>10d}" for n in rows) + "   order (least squares)")
for o in ("paper", "accurate", "deconvolved"):
    e = [S(f"hb_{o}_ny{n}") for n in rows]
    ok = [(n, s["err_l2_rel"]) for n, s in zip(rows, e) if s]
    order = np.polyfit(np.log([1.0 / (n - 1) for n, _ in ok]), np.log([v for _, v in ok]), 1)[0] if len(ok) > 1 else float("nan")
    print(f"{o:10s} " + " ".join(f"{fmt(s):>10s}" for s in e) + f"   {order:.2f}")
print("Newtonian channel, relative L2 at steady state (21, 41 rows):")
for o in ("paper", "accurate"):
    print(f"  {o:10s} " + " ".join(f"{fmt(S(f'newt_{o}_ny{n}')):>10s}" for n in (21, 41)))
print("Shear-thickening (G = 20, k = 0.2, tau0 = 1, n = 1.5), 21 rows, relative L2:")
for o in ("paper", "accurate"):
    print(f"  {o:10s} {fmt(S(f'thick_{o}_ny21'))}")
print("Newtonian start-up, 21 rows: relative L2 against the series solution at t = 0.02, 0.1 s:")
def series(y, t, H, G, mu, rho):
    u = G / (2 * mu) * y * (H - y)
    for k in range(1, 400, 2):
        u -= 4 * G * H**2 / (mu * math.pi**3 * k**3) * np.sin(k * math.pi * y / H) * math.exp(-k**2 * math.pi**2 * mu / rho * t / H**2)
    return u
for o in ("paper", "accurate"):
    cells = []
    for T in (0.02, 0.1):
        s = S(f"startup_{o}_t{T}")
        if s is None:
            cells.append("-"); continue
        pr = np.genfromtxt(os.path.join(out, f"startup_{o}_t{T}", "profile.csv"), delimiter=",", names=True)
        ue = series(pr["y"], s["time"], s["height"], s["dpdx"] / s["rho0"], s["hb_k"], s["rho0"])
        cells.append(f"{np.sqrt(np.sum((pr['ux'] - ue)**2) / np.sum(ue**2)):.4g}")
    print(f"  {o:10s} " + " ".join(f"{c:>10s}" for c in cells))
print("  ... at t = 0.02 s with -dt 1e-4 (the spatial error alone):")
for o in ("paper", "accurate"):
    s = S(f"startup_{o}_t0.02_dt1e-4")
    if s is None:
        print(f"  {o:10s} -"); continue
    pr = np.genfromtxt(os.path.join(out, f"startup_{o}_t0.02_dt1e-4", "profile.csv"), delimiter=",", names=True)
    ue = series(pr["y"], s["time"], s["height"], s["dpdx"] / s["rho0"], s["hb_k"], s["rho0"])
    print(f"  {o:10s} {np.sqrt(np.sum((pr['ux'] - ue)**2) / np.sum(ue**2)):.4g}")
print("Cavity Re = 100, 16 x 16, against Ghia et al.: rms, max of the centreline velocities / U")
for name in ("cavity_paper", "cavity_accurate", "cavity_accurate_morris"):
    s = S(name)
    print(f"  {name:24s} " + ("-" if s is None else f"{s['reference_rms']:.4f} {s['reference_max']:.4f}"))
PY
