#!/usr/bin/env python3
"""Run hbsph once and check what it reports: a whole-run test for ctest.

  run_case.py --hbsph BIN --mpiexec MPIEXEC --ranks N --out DIR [checks] -- [hbsph options]

Checks (each may repeat):
  --max KEY=VALUE      summary.json[KEY] <= VALUE
  --min KEY=VALUE      summary.json[KEY] >= VALUE
  --equal KEY=VALUE    summary.json[KEY] == VALUE (compared as JSON text: true, "ok", 42)
  --ratio A/B=LO:HI    LO <= summary.json[A] / summary.json[B] <= HI
  --fail REGEX         refused input: exit code 64 (every rank), the whole output one line
                       "hbsph: error: ..." matching REGEX (no PETSc trace, no MPI banner, no per-rank
                       copies), and --out left as it was
  --diverge REGEX      a run that starts and then fails: non-zero exit, REGEX printed, and a
                       summary.json with status "failed" (the last good state is written)
  --same-key DIR KEY   summary.json[KEY] equals DIR/summary.json[KEY]
  --lattice CSV TOL    the mean ux of every particle row equals the lattice model's u(y) in CSV (y,u) within
                       TOL * max u (an independent implementation of the same discrete operator)
  --same-profile DIR TOL   profile.csv equals DIR/profile.csv row by row within TOL (max abs
                       difference over all columns relative to the column's max magnitude)
  --same-csv NAME DIR TOL  the same for the output file NAME (numeric columns; others must be equal)
  --expect REGEX       the output matches REGEX (a run that succeeds)
  --no-summary         the run writes no summary.json (e.g. -help): only the exit code and --expect
The output directory is removed first: the test owns it.
"""
import argparse, csv, json, os, re, shutil, subprocess, sys


def read_profile(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def compare_csv(path, ref, tol, failures):
    """Row by row, numeric columns within tol of the column's max magnitude, the others equal."""
    with open(path) as f:
        r1 = list(csv.reader(f))
    with open(ref) as f:
        r2 = list(csv.reader(f))
    if r1[0] != r2[0] or len(r1) != len(r2):
        failures.append(f"{path} and {ref} differ in shape: {len(r1)} vs {len(r2)} rows, header {r1[0]} vs {r2[0]}")
        return
    worst = 0.0
    for c, name in enumerate(r1[0]):
        try:
            a = [float(r[c]) for r in r1[1:]]
            b = [float(r[c]) for r in r2[1:]]
        except ValueError:
            if any(x[c] != y[c] for x, y in zip(r1[1:], r2[1:])):
                failures.append(f"column {name} of {path} differs from {ref}")
            continue
        scale = max(max((abs(v) for v in b), default=0.0), 1e-300)
        d = max((abs(x - y) for x, y in zip(a, b)), default=0.0) / scale
        worst = max(worst, d)
        if d > tol:
            failures.append(f"column {name} of {path} differs by {d:.3e} (relative to its max) > {tol}")
    print(f"check {path} against {ref}: worst relative difference {worst:.3e} (tol {tol})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hbsph", required=True)
    ap.add_argument("--mpiexec", required=True)
    ap.add_argument("--mpiflags", default="--allow-run-as-root --oversubscribe")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--keep-out", action="store_true", help="do not remove --out first (for runs into existing results)")
    ap.add_argument("--max", action="append", default=[])
    ap.add_argument("--min", action="append", default=[])
    ap.add_argument("--equal", action="append", default=[])
    ap.add_argument("--ratio", action="append", default=[])
    ap.add_argument("--fail")
    ap.add_argument("--diverge")
    ap.add_argument("--same-profile", nargs=2, metavar=("DIR", "TOL"))
    ap.add_argument("--same-key", nargs=2, action="append", default=[], metavar=("DIR", "KEY"))
    ap.add_argument("--lattice", nargs=2, metavar=("CSV", "TOL"))
    ap.add_argument("--same-csv", nargs=3, action="append", default=[], metavar=("NAME", "DIR", "TOL"))
    ap.add_argument("--expect", action="append", default=[])
    ap.add_argument("--no-summary", action="store_true")
    ap.add_argument("args", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    args = a.args[1:] if a.args[:1] == ["--"] else a.args

    if not a.keep_out:
        shutil.rmtree(a.out, ignore_errors=True)
    before = set(os.listdir(a.out)) if os.path.isdir(a.out) else None
    # -output_dir last: it overrides any options file given in args
    cmd = [a.mpiexec] + a.mpiflags.split() + ["-n", str(a.ranks), a.hbsph] + args + ["-output_dir", a.out]
    print("run:", " ".join(cmd), flush=True)
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = p.stdout
    print(out[-6000:])
    failures = []
    if a.fail:
        lines = [l for l in out.splitlines() if l.strip()]
        if p.returncode != 64:
            failures.append(f"expected exit code 64 (a refusal), got {p.returncode}")
        if len(lines) != 1 or not lines[0].startswith("hbsph: error: "):
            failures.append(f"expected one line 'hbsph: error: ...', got {len(lines)} lines")
        elif not re.search(a.fail, lines[0]):
            failures.append(f"expected the line to match {a.fail!r}")
        after = set(os.listdir(a.out)) if os.path.isdir(a.out) else None
        if after != before:
            failures.append(f"the refused run changed {a.out}: before {before}, after {after}")
    elif a.diverge:
        if p.returncode == 0:
            failures.append("expected a non-zero exit, got 0")
        if not re.search(a.diverge, out):
            failures.append(f"expected the output to match {a.diverge!r}")
        try:
            with open(os.path.join(a.out, "summary.json")) as f:
                s = json.load(f)
            if s.get("status") != "failed":
                failures.append(f"summary.json status is {s.get('status')!r}, expected 'failed'")
            if not any(n.startswith("checkpoint_") and n.endswith(".h5") for n in os.listdir(a.out)):
                failures.append("no checkpoint of the last good state was written")
        except OSError as e:
            failures.append(f"no summary.json of the last good state: {e}")
    else:
        for rx in a.expect:
            if not re.search(rx, out):
                failures.append(f"expected the output to match {rx!r}")
        if p.returncode != 0:
            failures.append(f"hbsph exited with {p.returncode}")
        elif not a.no_summary:
            with open(os.path.join(a.out, "summary.json")) as f:
                s = json.load(f)
            for spec, op, name in [(x, lambda v, t: v is not None and v <= t, "<=") for x in a.max] + \
                                  [(x, lambda v, t: v is not None and v >= t, ">=") for x in a.min]:
                key, val = spec.split("=")
                ok = op(s.get(key), float(val))
                print(f"check {key} = {s.get(key)} {name} {val}: {'ok' if ok else 'FAILED'}")
                if not ok:
                    failures.append(f"{key} = {s.get(key)} not {name} {val}")
            for spec in a.equal:
                key, val = spec.split("=", 1)
                ok = json.dumps(s.get(key)) == val
                print(f"check {key} = {json.dumps(s.get(key))} == {val}: {'ok' if ok else 'FAILED'}")
                if not ok:
                    failures.append(f"{key} = {s.get(key)} not == {val}")
            for spec in a.ratio:
                keys, rng = spec.split("=")
                ka, kb = keys.split("/")
                lo, hi = map(float, rng.split(":"))
                r = s[ka] / s[kb] if s.get(ka) is not None and s.get(kb) else None
                ok = r is not None and lo <= r <= hi
                print(f"check {ka}/{kb} = {s.get(ka)}/{s.get(kb)} = {r} in [{lo}, {hi}]: {'ok' if ok else 'FAILED'}")
                if not ok:
                    failures.append(f"{ka}/{kb} = {r} not in [{lo}, {hi}]")
            for ref_dir, key in a.same_key:
                with open(os.path.join(ref_dir, "summary.json")) as f:
                    ref = json.load(f)
                ok = s.get(key) == ref.get(key)
                print(f"check {key} = {s.get(key)} equals {ref.get(key)} of {ref_dir}: {'ok' if ok else 'FAILED'}")
                if not ok:
                    failures.append(f"{key} = {s.get(key)} differs from {ref.get(key)} of {ref_dir}")
            if a.lattice:
                h, rows = read_profile(os.path.join(a.out, "profile.csv"))
                iy, iu = h.index("y"), h.index("ux")
                lat = [tuple(map(float, l.split(","))) for l in open(a.lattice[0]).read().split()[1:]]
                umax = max(u for _, u in lat)
                worst = 0.0
                for y, u in lat:
                    row = [r[iu] for r in rows if abs(r[iy] - y) < 0.25 * s["dx"]]
                    if not row:
                        failures.append(f"no particles on the lattice row y = {y}")
                        continue
                    worst = max(worst, abs(sum(row) / len(row) - u) / umax)
                tol = float(a.lattice[1])
                print(f"check row-mean ux against the lattice model {a.lattice[0]}: worst {worst:.3e} of max u (tol {tol})")
                if worst > tol:
                    failures.append(f"profile differs from the lattice model by {worst:.3e} of max u > {tol}")
            if a.same_profile:
                a.same_csv.append(["profile.csv", a.same_profile[0], a.same_profile[1]])
            for name, ref_dir, tol in a.same_csv:
                compare_csv(os.path.join(a.out, name), os.path.join(ref_dir, name), float(tol), failures)
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
