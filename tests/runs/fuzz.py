#!/usr/bin/env python3
"""Fuzzed command lines: every run either refuses cleanly or runs and stops normally.

  fuzz.py --hbsph BIN --mpiexec MPIEXEC --source DIR --out DIR [--seed S] [--cases N] [--case K]
          [--ranks R] [--timeout T]

The option names are those hbsph's -help lists for this configuration (its own options and the
solver's, not PETSc's start-up options such as -start_in_debugger), the values random: negative, zero,
huge, nan, inf, not a number, empty, no value at all, very long, and now and then a sensible one so that
runs also start. Each case runs the benchmark at 11 rows on R ranks (default 2) for at most 3 steps
(-max_steps is set last, so it is not fuzzed) in an empty directory of its own, under a timeout, and must
  - refuse: exit code 64, the whole output one line "hbsph: error: ...", nothing left in its directory; or
  - run and stop: exit code 0 ("hbsph: done") or 1 ("hbsph: run stopped: ..."), no error trace;
and never: a signal or crash (sanitizer reports included), a hang (the timeout), a PETSc or HDF5 trace,
an MPI abort, a refusal on several lines or printed by several ranks, or files left by a refusal.
Seeded: case K of seed S is the same command line everywhere; a failure prints the command and how to
replay it (--seed S --case K). The number of cases: $HBSPH_FUZZ_CASES if set, else --cases (200).
"""
import argparse, os, random, re, shutil, signal, subprocess, sys, time

# Start-up and debugging options of PETSc itself are not in the list (-help prints them first, before
# hbsph's own section), and neither are these, whatever their value:
NOT_FUZZED = {
    "-max_steps",  # set last to 3: every case stays short
    "-help",       # sets up and stops: covered by the options-file and help runs
}
# ... nor the options of PETSc's that need what a test machine lacks: an X display (draw viewers and
# plots: PETSc prints its "Unable to open display" as PETSC ERROR lines and goes on without graphics) and
# petsc4py (the *_python monitors: Python's own traceback, then a PETSc error)
NOT_FUZZED_PATTERN = re.compile(r"(plot|_lg_|draw|_python)")
VALUES = {
    "negative": ["-1", "-0.5", "-1e300", "-2147483649", "-7"],
    "zero": ["0", "0.0", "-0"],
    "huge": ["1e300", "1.7e308", "2147483648", "99999999999999999999", "1e19", "100000000"],
    "nan_inf": ["nan", "inf", "-inf", "NaN", "Inf"],
    "not_a_number": ["abc", "1x", "--", "0x1g", "1,5", "yes?", "1e", "."],
    "empty": [""],
    "long": ["a" * 5000, "9" * 400, "x/" * 2100],
    "sensible": ["1", "0.5", "2", "3", "true", "false", "1e-3", "10"],
}
CATEGORIES = list(VALUES) + ["no_value"]


def option_names(a):
    """Option names from -help, from hbsph's own section on (PETSc's start-up options come before it)."""
    cmd = [a.mpiexec] + a.mpiflags.split() + ["-n", "1", a.hbsph, "-options_file", os.path.join(a.source, "inputs", "poiseuille.opts"), "-help"]
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
    lines = p.stdout.splitlines()
    start = next((i for i, l in enumerate(lines) if l.startswith("hbsph: SPH")), None)
    if p.returncode != 0 or start is None:
        sys.exit(f"FAILED: hbsph -help did not list its options (exit {p.returncode}):\n{p.stdout[-2000:]}")
    names = set()
    for l in lines[start:]:
        m = re.match(r"\s+(-[A-Za-z][A-Za-z0-9_]*)", l)
        if m and m.group(1) not in NOT_FUZZED and not NOT_FUZZED_PATTERN.search(m.group(1)):
            names.add(m.group(1))
    return sorted(names)


def make_case(names, seed, k):
    rng = random.Random(f"{seed}:{k}")
    args = []
    for _ in range(rng.choice([1, 1, 2, 3])):
        name = rng.choice(names)
        cat = rng.choice(CATEGORIES)
        args.append(name)
        if cat != "no_value":
            args.append(rng.choice(VALUES[cat]))
    return args


def shown(args):
    return " ".join(repr(x) if (x == "" or " " in x) else (x if len(x) < 60 else x[:20] + f"...({len(x)} chars)") for x in args)


def check(a, names, k, failures, outcomes):
    args = make_case(names, a.seed, k)
    case_dir = os.path.join(a.out, f"case_{k:05d}")
    shutil.rmtree(case_dir, ignore_errors=True)
    os.makedirs(case_dir)
    base = ["-options_file", os.path.join(a.source, "inputs", "poiseuille.opts"), "-ny", "11", "-progress_interval", "0", "-output_dir", "out"]
    cmd = [a.mpiexec] + a.mpiflags.split() + ["-n", str(a.ranks), a.hbsph] + base + args + ["-max_steps", "3"]
    t0 = time.time()
    p = subprocess.Popen(cmd, cwd=case_dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=a.timeout)
        hung = False
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        hung = True
    rc = p.returncode
    lines = [l for l in out.splitlines() if l.strip()]
    why = []
    if hung:
        why.append(f"hang: no exit within {a.timeout} s")
    elif rc < 0 or rc > 128:
        why.append(f"killed by a signal (exit {rc})")
    for pat, what in [("PETSC ERROR", "a PETSc error trace"), ("HDF5-DIAG", "an HDF5 diagnostic"), ("MPI_ABORT", "an MPI abort"),
                      ("AddressSanitizer|LeakSanitizer|runtime error:", "a sanitizer report"), ("Caught signal", "a signal"),
                      ("terminated normally, but|exited with non-zero status", "an mpiexec banner")]:
        if re.search(pat, out):
            why.append(what)
    kind = "?"
    if not hung and not why:
        if rc == 64:
            kind = "refused"
            if len(lines) != 1 or not lines[0].startswith("hbsph: error: "):
                why.append(f"a refusal of {len(lines)} lines (one 'hbsph: error: ...' line expected)")
            left = os.listdir(case_dir)
            if left:
                why.append(f"the refusal left files behind: {left[:5]}")
        elif rc in (0, 1):
            kind = "ran" if rc == 0 else "stopped"
            if rc == 0 and not any(l.startswith("hbsph: done:") for l in lines):
                why.append("exit 0 without 'hbsph: done'")
            if rc == 1 and not any(l.startswith("hbsph: run stopped:") for l in lines):
                why.append("exit 1 without 'hbsph: run stopped'")
            if any(l.startswith("hbsph: error:") for l in lines):
                why.append("a run that went on after 'hbsph: error:'")
        else:
            why.append(f"unexpected exit code {rc}")
    outcomes[kind if not why else "FAILED"] = outcomes.get(kind if not why else "FAILED", 0) + 1
    if why:
        failures.append(f"case {k} ({time.time() - t0:.1f} s): {'; '.join(why)}\n    hbsph {shown(args)}\n    replay: fuzz.py ... --seed {a.seed} --case {k}\n    output: " + "\n            ".join(out.splitlines()[-12:]))
    elif a.keep == 0:
        shutil.rmtree(case_dir, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    for k in ("--hbsph", "--mpiexec", "--source", "--out"):
        ap.add_argument(k, required=True)
    ap.add_argument("--mpiflags", default="--allow-run-as-root --oversubscribe")
    ap.add_argument("--seed", type=int, default=int(os.environ.get("HBSPH_FUZZ_SEED", "16")))
    ap.add_argument("--cases", type=int, default=200, help="$HBSPH_FUZZ_CASES overrides it")
    ap.add_argument("--case", type=int, help="run only this case (replay)")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=float(os.environ.get("HBSPH_FUZZ_TIMEOUT", "90")))
    ap.add_argument("--keep", type=int, default=0, help="keep the case directories")
    a = ap.parse_args()
    if os.environ.get("HBSPH_FUZZ_CASES"):
        a.cases = int(os.environ["HBSPH_FUZZ_CASES"])
    shutil.rmtree(a.out, ignore_errors=True)
    os.makedirs(a.out)
    names = option_names(a)
    print(f"fuzz: {len(names)} option names from -help, seed {a.seed}, {a.cases if a.case is None else 1} case(s) on {a.ranks} rank(s)", flush=True)
    failures, outcomes = [], {}
    t0 = time.time()
    for k in [a.case] if a.case is not None else range(a.cases):
        check(a, names, k, failures, outcomes)
    print(f"fuzz: {outcomes} in {time.time() - t0:.0f} s")
    if failures:
        print(f"FAILED: {len(failures)} case(s)\n" + "\n".join(failures))
        return 1
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
