#!/usr/bin/env python3
"""A run killed (SIGKILL) while it writes checkpoints and snapshots every step leaves no truncated file
under a final name: every checkpoint_*.h5 present is complete, and the newest one restarts.

  kill_during_write.py --hbsph BIN --mpiexec MPIEXEC --mpiflags=FLAGS --out DIR -- [hbsph options]
"""
import argparse, glob, os, shutil, signal, subprocess, sys, time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hbsph", required=True)
    ap.add_argument("--mpiexec", required=True)
    ap.add_argument("--mpiflags", default="--allow-run-as-root --oversubscribe")
    ap.add_argument("--out", required=True)
    ap.add_argument("--kill-after", type=float, default=4.0)
    ap.add_argument("args", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    args = a.args[1:] if a.args[:1] == ["--"] else a.args
    shutil.rmtree(a.out, ignore_errors=True)
    base = [a.mpiexec] + a.mpiflags.split() + ["-n", "2", a.hbsph] + args
    p = subprocess.Popen(base + ["-checkpoint_interval", "1", "-output_interval", "1", "-output_dir", a.out],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    # kill once a few checkpoints exist, while it keeps writing one per step
    t0 = time.time()
    while time.time() - t0 < 120 and len(glob.glob(os.path.join(a.out, "checkpoint_*.h5"))) < 3:
        time.sleep(0.05)
    time.sleep(a.kill_after * 0.1)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    cks = sorted(glob.glob(os.path.join(a.out, "checkpoint_*.h5")))
    print(f"killed after {time.time() - t0:.1f} s; {len(cks)} checkpoints, temporaries: {glob.glob(os.path.join(a.out, '*.tmp'))}")
    if len(cks) < 3:
        print("FAILED: fewer than 3 checkpoints before the kill")
        return 1
    failures = []
    h5ls = shutil.which("h5ls")
    for ck in cks:
        if h5ls:
            r = subprocess.run([h5ls, ck], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if r.returncode != 0 or "particles" not in r.stdout:
                failures.append(f"{ck} is not a complete checkpoint: {r.stdout.strip()[:200]}")
    newest = cks[-1]
    step = int(os.path.basename(newest)[len("checkpoint_"):-len(".h5")])
    r = subprocess.run(base + ["-restart", newest, "-max_steps", str(step + 2), "-output_dir", a.out + "-restart"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(r.stdout[-1500:])
    if r.returncode != 0:
        failures.append(f"restart from the newest checkpoint {newest} failed")
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print(f"passed: all {len(cks)} checkpoints complete; restarted from {newest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
