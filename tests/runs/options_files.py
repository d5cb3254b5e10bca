#!/usr/bin/env python3
"""Options files that include others work from wherever a user runs them (src/options_files.c).

  options_files.py --hbsph BIN --mpiexec MPIEXEC --source DIR --cmake CMAKE --build DIR --out DIR

inputs/newtonian.opts includes poiseuille.opts (-ny 21, -hb_k 0.5, ...) and sets -rheology newtonian and
-viscous_scheme explicit, so a run's summary.json shows whether both files were read. Each case is a
2-step run checked through summary.json, or a refusal checked for its one line:
  1. from another directory, with the source tree's file;
  2. from an installed tree (cmake --install), in share/hbsph/inputs, as the README invites;
  3. a user's copy of both files with the copied poiseuille.opts edited (-ny 13): the copy is included;
  4. an include written relative to the working directory (inputs/poiseuille.opts) still works there;
  5. PETSc's order: options after -options_file override it, options before it are overridden;
  6. a missing include and an include loop are refused in one line naming the files, nothing written.
"""
import argparse, json, os, shutil, subprocess, sys


def main():
    ap = argparse.ArgumentParser()
    for k in ("--hbsph", "--mpiexec", "--source", "--cmake", "--build", "--out"):
        ap.add_argument(k, required=True)
    ap.add_argument("--mpiflags", default="--allow-run-as-root --oversubscribe")
    a = ap.parse_args()
    shutil.rmtree(a.out, ignore_errors=True)
    os.makedirs(a.out)
    inputs = os.path.join(a.source, "inputs")
    failures = []

    def run(name, args, cwd, hbsph=a.hbsph):
        out = os.path.join(a.out, name)
        cmd = [a.mpiexec] + a.mpiflags.split() + ["-n", "1", hbsph] + args + ["-max_steps", "2", "-progress_interval", "0", "-output_dir", out]
        p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        print(f"[{name}] cwd {cwd}: {' '.join(cmd)}\n" + p.stdout[-1500:])
        return p, out

    def expect(name, args, cwd, keys, hbsph=a.hbsph):
        p, out = run(name, args, cwd, hbsph)
        if p.returncode != 0:
            failures.append(f"{name}: exit code {p.returncode}")
            return
        s = json.load(open(os.path.join(out, "summary.json")))
        for k, v in keys.items():
            if s.get(k) != v:
                failures.append(f"{name}: summary.json {k} = {s.get(k)!r}, expected {v!r}")

    def refuse(name, args, cwd, words):
        p, out = run(name, args, cwd)
        lines = [l for l in p.stdout.splitlines() if l.strip()]
        if p.returncode != 64 or len(lines) != 1 or not lines[0].startswith("hbsph: error: -options_file"):
            failures.append(f"{name}: expected one refusal line and exit 64, got {p.returncode}: {lines[:3]}")
        elif not all(w in lines[0] for w in words):
            failures.append(f"{name}: the refusal does not name {words}: {lines[0]}")
        if os.path.exists(out):
            failures.append(f"{name}: the refused run wrote {out}")

    both = {"rheology": "newtonian", "viscous_scheme": "explicit", "ny": 21, "hb_k": 0.5}
    elsewhere = os.path.join(a.out, "elsewhere")
    os.makedirs(elsewhere)
    expect("other_directory", ["-options_file", os.path.join(inputs, "newtonian.opts")], elsewhere, both)

    prefix = os.path.join(a.out, "prefix")
    p = subprocess.run([a.cmake, "--install", a.build, "--prefix", prefix], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:
        failures.append("cmake --install failed:\n" + p.stdout[-2000:])
    else:
        installed = os.path.join(prefix, "share", "hbsph", "inputs")
        expect("installed", ["-options_file", "newtonian.opts"], installed, both, hbsph=os.path.join(prefix, "bin", "hbsph"))
        expect("installed_solver", ["-options_file", "solver-picard.opts"], installed, {"ny": 21, "viscous_scheme": "implicit"}, hbsph=os.path.join(prefix, "bin", "hbsph"))

    copy = os.path.join(a.out, "user_copy")
    os.makedirs(copy)
    shutil.copy(os.path.join(inputs, "newtonian.opts"), copy)
    with open(os.path.join(inputs, "poiseuille.opts")) as f:
        text = f.read().replace("-ny 21", "-ny 13")
    with open(os.path.join(copy, "poiseuille.opts"), "w") as f:
        f.write(text)
    expect("user_copy", ["-options_file", os.path.join(copy, "newtonian.opts")], elsewhere, dict(both, ny=13))

    old = os.path.join(a.out, "old_style.opts")
    with open(old, "w") as f:
        f.write("-options_file inputs/poiseuille.opts\n-rheology newtonian\n-viscous_scheme explicit\n")
    expect("working_directory", ["-options_file", old], a.source, both)

    nf = os.path.join(inputs, "newtonian.opts")
    expect("later_overrides", ["-options_file", nf, "-ny", "15"], elsewhere, dict(both, ny=15))
    expect("earlier_overridden", ["-ny", "15", "-options_file", nf], elsewhere, both)

    missing = os.path.join(a.out, "missing.opts")
    with open(missing, "w") as f:
        f.write("# includes a file that is not there\n-options_file nowhere.opts\n")
    refuse("missing_include", ["-options_file", missing], elsewhere, ["nowhere.opts", "line 2 of " + missing])
    loop = os.path.join(a.out, "loop.opts")
    with open(loop, "w") as f:
        f.write("-options_file loop.opts\n")
    refuse("include_loop", ["-options_file", loop], elsewhere, ["loop.opts", "nested deeper"])

    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
