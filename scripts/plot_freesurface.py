#!/usr/bin/env python3
"""Pictures of the free-surface scenes (issue 12): PNG frames of 2D runs and their final shapes.

  plot_freesurface.py frames RUN_DIR --out DIR [--every K]
      one PNG per snapshot (snap_NNNNNN.h5): the fluid particles coloured by speed (left) and yielded /
      unyielded (right, with the free-surface particles ringed), the walls in grey
  plot_freesurface.py front RUN_DIR [RUN_DIR ...] --out FIG.png [--reference tests/data/martin_moyce_1952_n2.csv]
      the dam-break front Z(T) of each run (front.csv) against the measured points
  plot_freesurface.py incline RUN_DIR [RUN_DIR ...] --out FIG.png
      the incline's velocity profile (profile.csv, u against y) of each run against the closed form
  plot_freesurface.py slump RUN_DIR [RUN_DIR ...] --out FIG.png
      the slump's final surface (surface.csv) of each run against the shallow-layer deposit
      h = sqrt(2 tau0 (R - |x|) / (rho0 g)) and Pashias' final height (summary.json)

Snapshots open in ParaView through snapshots.xmf (fields free_surface and yielded). Needs Debian's
python3-matplotlib, numpy and h5py (scripts/setup.sh installs them).
"""
import argparse
import csv
import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def summary(run):
    with open(os.path.join(run, "summary.json")) as f:
        return json.load(f)


def columns(path):
    with open(path) as f:
        rows = list(csv.DictReader(x for x in f if not x.startswith("#")))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]} if rows else {}


def frames(a):
    import h5py
    snaps = sorted(glob.glob(os.path.join(a.runs[0], "snap_*.h5")))[:: max(1, a.every)]
    if not snaps:
        raise SystemExit(f"no snapshots in {a.runs[0]}")
    os.makedirs(a.out, exist_ok=True)
    vmax = 0.0
    for fn in snaps:  # one colour scale for the whole film
        with h5py.File(fn, "r") as f:
            fluid = f["kind"][:] == 0
            vmax = max(vmax, float(np.max(np.linalg.norm(f["velocity"][:][fluid], axis=1), initial=0.0)))
    for fn in snaps:
        with h5py.File(fn, "r") as f:
            x, v, kind = f["position"][:], f["velocity"][:], f["kind"][:]
            yl = f["yielded"][:]
            fs = f["free_surface"][:] if "free_surface" in f else np.zeros(len(kind))
            t = float(f.attrs["time"])
        fl, wl = kind == 0, kind != 0
        fig, ax = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
        for k in range(2):
            ax[k].scatter(x[wl, 0], x[wl, 1], s=3, c="0.7", marker="s", lw=0)
            ax[k].set_aspect("equal")
            ax[k].set_xlabel("x (m)")
        sc = ax[0].scatter(x[fl, 0], x[fl, 1], s=5, c=np.linalg.norm(v[fl], axis=1), cmap="viridis", vmin=0, vmax=vmax or 1, lw=0)
        fig.colorbar(sc, ax=ax[0], label="|u| (m/s)", shrink=0.8)
        ax[1].scatter(x[fl, 0], x[fl, 1], s=5, c=np.where(yl[fl] > 0.5, "tab:red", "tab:blue"), lw=0)
        surf = fl & (fs == 2)
        ax[1].scatter(x[surf, 0], x[surf, 1], s=14, facecolors="none", edgecolors="k", lw=0.4)
        ax[0].set_ylabel("y (m)")
        ax[0].set_title(f"speed, t = {t:.4g} s")
        ax[1].set_title("yielded (red) / unyielded (blue); free surface ringed")
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, os.path.basename(fn).replace(".h5", ".png")), dpi=100)
        plt.close(fig)
    print(f"wrote {len(snaps)} frames to {a.out}")


def front(a):
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for run in a.runs:
        c, s = columns(os.path.join(run, "front.csv")), summary(run)
        ax.plot(c["T"], c["Z"], "-", label=f"n = {s.get('dambreak_n')} ({s.get('rheology')})")
    if a.reference:
        r = columns(a.reference)
        ax.plot(r["T"], r["Z"], "ko", ms=4, label="Martin & Moyce 1952 (n^2 = 2)")
    ax.set_xlabel("T = t sqrt(2 g / a)")
    ax.set_ylabel("Z = x_front / a")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)


def incline(a):
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import study_lib as L
    fig, ax = plt.subplots(figsize=(6, 4.2))
    s = None
    for run in a.runs:
        s, p = summary(run), columns(os.path.join(run, "profile.csv"))
        ax.plot(p["ux"], p["y"], ".", ms=4, label=f"{s.get('incline_n')} rows: L2 {s.get('err_l2_rel', float('nan')):.3g}")
    if s:
        h = s["incline_depth"]
        k, n, tau0 = L.exact_params(s["rheology"], s["hb_k"], s["hb_n"], s["hb_tau0"])
        y = np.linspace(0, h, 200)
        ax.plot(L.poiseuille_exact(y, 2 * h, s["drive"], k, n, tau0), y, "k-", label="closed form")
    ax.set_xlabel("u (m/s)")
    ax.set_ylabel("y (m), normal to the plane")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)


def slump(a):
    fig, ax = plt.subplots(figsize=(7, 4))
    for run in a.runs:
        s, c = summary(run), columns(os.path.join(run, "surface.csv"))
        xk = "x" if "x" in c else "r"
        m = c["h"] > 0
        line, = ax.plot(c[xk][m], c["h"][m], "-", label=f"tau' = {s['tau_prime']:.3g}: s/H0 {s['slump_ratio']:.3f} (Pashias {s['slump_ratio_pashias']:.3f})")
        R = 0.5 * s["spread_lubrication"]
        tau0, g, rho = s["hb_tau0"], s["gravity"], s["rho0"]
        xs = np.linspace(-R if xk == "x" else 0, R, 300)
        ax.plot(xs, np.sqrt(np.maximum(2 * tau0 * (R - np.abs(xs)) / (rho * g), 0)), "--", color=line.get_color(), lw=0.8)
        ax.axhline(s["slump_height"] * (1 - s["slump_ratio_pashias"]), color=line.get_color(), ls=":", lw=0.8)
    ax.set_xlabel("x (m)" if xk == "x" else "r (m)")
    ax.set_ylabel("h (m)")
    ax.set_title("final surface (solid); shallow-layer deposit (dashed); Pashias height (dotted)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["frames", "front", "incline", "slump"])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--reference")
    a = ap.parse_args()
    {"frames": frames, "front": front, "incline": incline, "slump": slump}[a.what](a)


if __name__ == "__main__":
    main()
