#!/usr/bin/env python3
"""valgrind memcheck on a short 1-rank run: no definite leak and no invalid access whose stack passes
through hbsph's own code (Open MPI, hwloc and PETSc keep allocations of their own until exit; those are
not ours to fix and are not counted).

  valgrind_leaks.py --hbsph BIN --out DIR -- [hbsph options]
"""
import argparse, re, shutil, subprocess, sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hbsph", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("args", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    args = a.args[1:] if a.args[:1] == ["--"] else a.args
    vg = shutil.which("valgrind")
    if not vg:
        print("FAILED: valgrind is not installed (scripts/setup.sh installs it)")
        return 1
    shutil.rmtree(a.out, ignore_errors=True)
    cmd = [vg, "--leak-check=full", "--show-leak-kinds=definite", "--num-callers=40", a.hbsph] + args + ["-output_dir", a.out]
    print("run:", " ".join(cmd), flush=True)
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = r.stdout
    ours = re.compile(r"(Hbsph\w+|/src/[\w/]+\.c:)")  # a frame of ours below the allocation; main() alone is every stack
    # hbsph calls MPI_Init and MPI_Finalize itself (HbsphStart, HbsphEnd): what Open MPI keeps from them is not ours
    mpi_own = re.compile(r"(ompi_mpi_init|ompi_mpi_finalize|PMPI_Init|orte_init|orte_finalize)")
    blocks = re.split(r"\n==\d+== \n", out)
    bad = []
    for b in blocks:
        if ("definitely lost" in b or "Invalid read" in b or "Invalid write" in b or "uninitialised" in b) and ours.search(b) and not ("definitely lost" in b and mpi_own.search(b)):
            bad.append(b.strip())
    summary = [l for l in out.splitlines() if "definitely lost:" in l or "ERROR SUMMARY" in l]
    print("\n".join(summary))
    if r.returncode != 0:
        print(out[-3000:])
        print(f"FAILED: hbsph under valgrind exited with {r.returncode}")
        return 1
    if bad:
        print("FAILED: problems in hbsph's own code:\n\n" + "\n\n".join(bad[:10]))
        return 1
    print("passed: no definite leak or invalid access in hbsph's own code")
    return 0


if __name__ == "__main__":
    sys.exit(main())
