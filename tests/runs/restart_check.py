#!/usr/bin/env python3
"""A restarted run against the uninterrupted one.

  restart_check.py --hbsph BIN --mpiexec MPIEXEC --out DIR --steps N --at K [--ranks R]
                   [--restart-ranks R2] [--tol TOL] [--also-checkpointing] [--keys K1,K2,...]
                   -- [hbsph options]

Runs (each into its own directory under DIR):
  straight   N steps on R ranks, no checkpoint at all: the uninterrupted run;
  first      K steps on R ranks, a checkpoint at step K;
  continued  from that checkpoint to step N on R2 ranks (default R);
  [written]  with --also-checkpointing: N steps on R ranks writing a checkpoint every K steps.
On as many ranks (R2 = R, tol 0) the continued run must be bitwise the uninterrupted one: profile.csv
byte for byte, and the same steps, Newton and Krylov iteration counts, rebuilds and repartitions; a run
that writes checkpoints must equal one that does not (writing changes nothing). On another number of
ranks the summation order differs, so the profile is compared within TOL of each column's maximum.
--keys: more summary.json keys that must be equal (the state a checkpoint carries, e.g. the energy balance).
"""
import argparse, csv, json, os, shutil, subprocess, sys


def read(path):
    with open(os.path.join(path, "profile.csv")) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hbsph", required=True)
    ap.add_argument("--mpiexec", required=True)
    ap.add_argument("--mpiflags", default="--allow-run-as-root --oversubscribe")
    ap.add_argument("--out", required=True)
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--at", type=int, required=True)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--restart-ranks", type=int)
    ap.add_argument("--tol", type=float, default=0.0)
    ap.add_argument("--also-checkpointing", action="store_true")
    ap.add_argument("--keys", default="", help="comma-separated summary.json keys that must be equal too")
    ap.add_argument("args", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    args = a.args[1:] if a.args[:1] == ["--"] else a.args
    rr = a.restart_ranks or a.ranks
    shutil.rmtree(a.out, ignore_errors=True)
    os.makedirs(a.out)
    failures = []

    def run(name, ranks, extra):
        out = os.path.join(a.out, name)
        cmd = [a.mpiexec] + a.mpiflags.split() + ["-n", str(ranks), a.hbsph] + args + ["-progress_interval", "0"] + extra + ["-output_dir", out]
        print("run:", " ".join(cmd), flush=True)
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        print(p.stdout[-1500:])
        if p.returncode != 0:
            failures.append(f"{name}: exit code {p.returncode}")
        return out

    straight = run("straight", a.ranks, ["-max_steps", str(a.steps)])
    first = run("first", a.ranks, ["-max_steps", str(a.at), "-checkpoint_interval", str(a.at)])
    ckpt = os.path.join(first, f"checkpoint_{a.at:08d}.h5")
    continued = run("continued", rr, ["-max_steps", str(a.steps), "-restart", ckpt])
    pairs = [("continued", continued)]
    if a.also_checkpointing:
        pairs.append(("written", run("written", a.ranks, ["-max_steps", str(a.steps), "-checkpoint_interval", str(a.at)])))
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    ref = json.load(open(os.path.join(straight, "summary.json")))
    for name, d in pairs:
        s = json.load(open(os.path.join(d, "summary.json")))
        # on another number of ranks GAMG's aggregates differ, so only the Newton iterations must agree
        keys = ["steps", "snes_iterations"] + (["ksp_iterations", "rebuilds", "repartitions"] if rr == a.ranks or name != "continued" else [])
        keys += [k for k in a.keys.split(",") if k]
        for k in keys:
            if s.get(k) != ref.get(k):
                failures.append(f"{name}: summary.json {k} = {s.get(k)} against {ref.get(k)} uninterrupted")
        if a.tol == 0.0 and (name != "continued" or rr == a.ranks):
            same = open(os.path.join(d, "profile.csv"), "rb").read() == open(os.path.join(straight, "profile.csv"), "rb").read()
            print(f"check {name} profile.csv byte for byte against the uninterrupted run: {'same' if same else 'DIFFERENT'}")
            if not same:
                failures.append(f"{name}: profile.csv differs from the uninterrupted run's")
        else:
            h1, r1 = read(d)
            h2, r2 = read(straight)
            if h1 != h2 or len(r1) != len(r2):
                failures.append(f"{name}: profiles differ in shape")
                continue
            worst = 0.0
            for c in range(len(h1)):
                scale = max(max(abs(r[c]) for r in r2), 1e-300)
                worst = max(worst, max(abs(x[c] - y[c]) for x, y in zip(r1, r2)) / scale)
            print(f"check {name} profile against the uninterrupted run: worst {worst:.3e} of a column's max (tol {a.tol})")
            if worst > a.tol:
                failures.append(f"{name}: profile differs by {worst:.3e} > {a.tol}")
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
