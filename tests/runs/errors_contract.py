#!/usr/bin/env python3
"""The contract of src/errors.c, on 2 ranks: a refusal is one line on rank 0 and exit code 64 on every rank,
an internal failure keeps PETSc's full trace, and a refusal found by one rank only does not hang.

  errors_contract.py --driver BIN --hbsph BIN --mpiexec MPIEXEC --source DIR --out DIR

Each rank's own exit code is seen by running it under sh, which prints "rank R exit C" after it.
"""
import argparse, os, re, shutil, subprocess, sys, time


def main():
    ap = argparse.ArgumentParser()
    for k in ("--driver", "--hbsph", "--mpiexec", "--source", "--out"):
        ap.add_argument(k, required=True)
    ap.add_argument("--mpiflags", default="--allow-run-as-root --oversubscribe")
    a = ap.parse_args()
    shutil.rmtree(a.out, ignore_errors=True)
    os.makedirs(a.out)
    failures = []

    def run(name, prog, args, env=None, timeout=120):
        wrapped = ["sh", "-c", '"$@"; echo "rank ${OMPI_COMM_WORLD_RANK} exit $?"', "sh", prog] + args
        cmd = [a.mpiexec] + a.mpiflags.split() + ["-n", "2"] + wrapped
        t0 = time.time()
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout, cwd=a.out,
                           env=dict(os.environ, **(env or {})))
        print(f"[{name}] {time.time() - t0:.1f} s: {' '.join(cmd)}\n{p.stdout[-3000:]}")
        codes = {int(r): int(c) for r, c in re.findall(r"rank (\d+) exit (\d+)", p.stdout)}
        lines = [l for l in p.stdout.splitlines() if l.strip() and not re.match(r"rank \d+ exit \d+$", l)]
        return p, codes, lines, time.time() - t0

    def refusal(name, prog, args, line_re):
        p, codes, lines, _ = run(name, prog, args)
        if codes != {0: 64, 1: 64}:
            failures.append(f"{name}: exit codes per rank {codes}, expected 64 on both")
        if len(lines) != 1 or not re.fullmatch(line_re, lines[0]):
            failures.append(f"{name}: expected the one line {line_re!r}, got {lines[:4]}")

    refusal("refuse", a.driver, ["-mode", "refuse"], r"hbsph: error: -test_value 3: allowed > 5")
    refusal("petsc_option", a.driver, ["-mode", "petsc_option", "-test_real", "abc"], r"hbsph: error: -test_real abc: not a number")
    bench = ["-options_file", os.path.join(a.source, "inputs", "poiseuille.opts"), "-output_dir", os.path.join(a.out, "never")]
    refusal("hbsph_nan", a.hbsph, bench + ["-hb_k", "nan"], r"hbsph: error: -hb_k nan: allowed > 0")
    refusal("hbsph_not_checkpoint", a.hbsph, bench + ["-restart", os.path.join(a.source, "inputs", "poiseuille.opts")],
            r"hbsph: error: -restart .*poiseuille\.opts: is not an hbsph checkpoint: not an HDF5 file")
    if os.path.exists(os.path.join(a.out, "never")):
        failures.append("a refused run created its -output_dir")

    # Internal failures: PETSc's trace, PETSc's own exit (not the refusal's 64). Each rank prints its trace and
    # leaves main without MPI_Finalize; the first to leave ends the job (Open MPI kills the others, as after
    # PETSc's own MPI_Abort), so which rank's trace is shown is a race: any one rank's whole trace passes.
    for mode, text in [("internal", "a deliberate internal error"), ("late", "an argument error after the input phase")]:
        p, codes, lines, _ = run(mode, a.driver, ["-mode", mode])
        if p.returncode in (0, 64):
            failures.append(f"{mode}: exit code {p.returncode}, expected PETSc's error code")
        if not re.search(r"\[\d+\]PETSC ERROR: " + text, p.stdout) or not re.search(r"\[\d+\]PETSC ERROR: #1 Body\(\)", p.stdout):
            failures.append(f"{mode}: no PETSc trace with the message and the frames")
        if "hbsph: error:" in p.stdout:
            failures.append(f"{mode}: an internal failure was shown as a refusal")

    # Bad input seen by rank 1 only, rank 0 in a barrier: the agreement times out (HBSPH_AGREE_TIMEOUT
    # 3 s here) and the refusing rank prints its line and aborts the job, instead of hanging.
    p, codes, lines, t = run("refuse_rank1", a.driver, ["-mode", "refuse_rank1"], env={"HBSPH_AGREE_TIMEOUT": "3"}, timeout=100)
    if p.returncode == 0 or "hbsph: error: -test_value 1: allowed on rank 0 only" not in p.stdout:
        failures.append(f"refuse_rank1: exit {p.returncode}, expected a non-zero exit with the refusal line")
    if t > 60:
        failures.append(f"refuse_rank1: took {t:.0f} s (the agreement should give up after 3 s)")

    p, codes, lines, _ = run("ok", a.driver, ["-mode", "ok"])
    if codes != {0: 0, 1: 0} or lines:
        failures.append(f"ok: exit codes {codes} and output {lines[:3]}, expected 0 and nothing")

    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
