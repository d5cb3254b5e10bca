"""The lid-driven cavity study (issue 11), a part of scripts/study.py (`--studies cavity`):

1. Newtonian, Re = 100 (inputs/cavity.opts), at several resolutions N: the centreline velocities against
   Ghia, Ghia & Shin 1982 (tests/data/ghia1982_re100.csv), RMS and largest deviation at their points.
2. Bingham in the creeping-flow limit (inputs/cavity-bingham.opts) at Bn = 0 ... 1000 with the implicit
   step: time, steps, Newton iterations per step, wall time, unyielded fraction, the yielded regions.
3. The regularisation tightened at one Bingham number until the centreline profiles stop changing.
3b. Bingham against Bleyer et al. 2015 (tests/data/bleyer2015_cavity_bi*.csv): u on the vertical centreline
   at Bi = tau0 L/(mu U) = 0, 2, 5, 20, with the paper's operators and the bi-viscosity model, and with the
   inputs' accurate operators and Bercovier-Engelman regularisation, RMS and largest deviation at their 99
   interior points. Parts 2, 3 and 4 keep the paper's set (PAPER_SET), with which their tables were made.
4. Explicit viscosity at the highest Bingham numbers: its time step and the wall time it would need to
   reach the implicit run's steady state (extrapolated from a run of a fixed number of steps).

Every number comes from the runs' summary.json, centreline.csv and reference.csv.
"""
import csv
import os

import study_lib as L

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CAVITY_OPTS = os.path.join(REPO, "inputs", "cavity.opts")
BINGHAM_OPTS = os.path.join(REPO, "inputs", "cavity-bingham.opts")
GHIA = os.path.join(REPO, "tests", "data", "ghia1982_re100.csv")
BLEYER = os.path.join(REPO, "tests", "data", "bleyer2015_cavity_bi{bi}.csv")
# the option sets of the comparison with Bleyer et al.: the paper's operators with bi-viscosity gd0 = 1e-3
# (the inputs' until 2026-12-22), and the accurate operators with the smooth Bercovier-Engelman
# regularisation (gd0 = 1e-2: docs/RESULTS.md, its centrelines change by 1.9e-3 U from there to 1e-3 at
# N = 25, Bn = 10), with the rate of strain and (the inputs' since 2026-12-24) the gradient norm as the
# viscosity's argument (-shear_rate_norm), given explicitly so that the table does not follow the inputs
# The paper's operators with the bi-viscosity model: the inputs' set before 2026-12-22, kept by the Bingham
# series, the regularisation and the explicit runs below, whose tables were measured with it
PAPER_SET = ["-operators", "paper", "-rheology", "bingham", "-hb_gamma0", "1e-3", "-shear_rate_norm", "strain"]
BLEYER_SETS = [("paper + bi-viscosity", PAPER_SET),
               ("accurate + Bercovier-Engelman, strain norm", ["-operators", "accurate", "-rheology", "bercovier_engelman", "-hb_n", "1", "-hb_gamma0", "1e-2", "-shear_rate_norm", "strain"]),
               ("accurate + Bercovier-Engelman, gradient norm (the inputs')", ["-operators", "accurate", "-rheology", "bercovier_engelman", "-hb_n", "1", "-hb_gamma0", "1e-2", "-shear_rate_norm", "gradient"])]

# per study mode: smoke runs every path once on tiny cases
MODES = {
    "smoke": dict(newtonian_n=[12], newtonian_extra=["-t_final", "0.3"], bingham_n=12, bn=[0, 10], bingham_extra=["-t_final", "0.002"],
                  reg_bn=10, reg_gamma0=[1e-2, 1e-3], explicit_bn=[10], explicit_steps=20, bleyer_bi=[5], timeout=120.0),
    # the Bingham series at N = 12, where every Bingham number reaches steady state (docs/RESULTS.md "Bingham
    # cavity"): gd0 = 0.1 for the series (at N = 12 the paper's particle shear rate sees no plug below it);
    # steady from windows of 0.05 s (5 viscous times rho L^2 / mu) changing by less than 10% per second
    "coarse": dict(newtonian_n=[], newtonian_extra=[], bingham_n=12, bingham_gamma0=1e-1, bn=[0, 1, 10, 100, 1000],
                   bingham_extra=["-t_final", "2", "-steady_window", "0.05", "-steady_interval", "10", "-steady_tol", "0.1", "-steady_average", "0.05"],
                   reg_bn=10, reg_gamma0=[1e-1, 1e-2, 1e-3], explicit_bn=[100, 1000], explicit_steps=200, bleyer_bi=[0, 2, 5, 20], timeout=1800.0),
    "full": dict(newtonian_n=[25, 50, 100], newtonian_extra=[], bingham_n=50, bn=[0, 1, 10, 100, 1000], bingham_extra=[],
                 reg_bn=100, reg_gamma0=[1e-1, 1e-2, 1e-3, 1e-4], explicit_bn=[100, 1000], explicit_steps=200, bleyer_bi=[0, 2, 5, 20],
                 bleyer_extra=["-t_final", "2", "-steady_window", "0.05", "-steady_interval", "10", "-steady_tol", "0.1", "-steady_average", "0.05"],
                 timeout=7200.0),
}
# the coarse series at N = 25 (the Newton preset's Picard fall-back lets gd0 = 1e-3 run through)
MODES["medium"] = dict(MODES["coarse"], bingham_n=25, timeout=3600.0)


def cavity_mode(a):
    """The cavity's own set (--cavity-mode), else the study's mode."""
    return getattr(a, "cavity_mode", None) or a.mode


def read_centreline(d):
    """centreline.csv as two lists of (coordinate, velocity): u(y) on the vertical line, v(x) on the horizontal."""
    v, h = [], []
    with open(os.path.join(d, "centreline.csv")) as f:
        for r in csv.DictReader(f):
            if r["line"] == "vertical":
                v.append((float(r["y"]), float(r["ux"])))
            else:
                h.append((float(r["x"]), float(r["uy"])))
    return v, h


def read_reference(path):
    pts = []
    with open(path) as f:
        for r in csv.DictReader(x for x in f if not x.startswith("#")):
            vert = r["line"] == "vertical"
            pts.append((vert, float(r["x"]), float(r["y"]), float(r["ux"] if vert else r["uy"])))
    return pts


def profile_change(d1, d2):
    """The largest difference of the centreline velocities of two runs (in units of the lid speed)."""
    a, b = read_centreline(d1), read_centreline(d2)
    worst = 0.0
    for la, lb in zip(a, b):
        for (_, u1), (_, u2) in zip(la, lb):
            worst = max(worst, abs(u1 - u2))
    return worst


def run_cavity(R, name, options_file, opts, limit, study="cavity"):
    rec = R.run(name, opts, limit, study, options_file=options_file)
    s = rec.get("summary") or {}
    rec["cavity"] = s
    return rec


def study_cavity(a, R, out):
    m = MODES[cavity_mode(a)]
    res = {"newtonian": [], "bingham": [], "reg": [], "bleyer": [], "explicit": [], "figs": []}
    # 1. Newtonian, Re = 100, against Ghia
    for n in m["newtonian_n"]:
        rec = run_cavity(R, f"cavity_re100_n{n}", CAVITY_OPTS, ["-cavity_n", str(n), "-cavity_reference", GHIA] + m["newtonian_extra"], m["timeout"])
        res["newtonian"].append((n, rec))
    # 2. Bingham, creeping flow, implicit
    G0 = ["-hb_gamma0", f"{m['bingham_gamma0']:g}"] if m.get("bingham_gamma0") else []
    for bn in m["bn"]:
        rec = run_cavity(R, f"cavity_bingham_bn{bn:g}_n{m['bingham_n']}", BINGHAM_OPTS,
                         PAPER_SET + ["-cavity_n", str(m["bingham_n"]), "-cavity_bn", f"{bn:g}"] + G0 + m["bingham_extra"], m["timeout"])
        res["bingham"].append((bn, rec))
    # 3. the regularisation
    for g0 in m["reg_gamma0"]:
        rec = run_cavity(R, f"cavity_bingham_bn{m['reg_bn']:g}_g{g0:g}", BINGHAM_OPTS,
                         PAPER_SET + ["-cavity_n", str(m["bingham_n"]), "-cavity_bn", f"{m['reg_bn']:g}", "-hb_gamma0", f"{g0:g}"] + m["bingham_extra"], m["timeout"])
        res["reg"].append((g0, rec))
    # 3b. against Bleyer et al. 2015 (their Bi = tau0 L/(mu U); hbsph's -cavity_bn = sqrt(2) Bi)
    for bi in m["bleyer_bi"]:
        for k, (label, opts) in enumerate(BLEYER_SETS):
            rec = run_cavity(R, f"cavity_bleyer_bi{bi:g}_n{m['bingham_n']}_set{k}", BINGHAM_OPTS,
                             ["-cavity_n", str(m["bingham_n"]), "-cavity_bn", f"{bi * 2 ** 0.5:.10g}", "-cavity_reference", BLEYER.format(bi=f"{bi:g}")]
                             + opts + m.get("bleyer_extra", m["bingham_extra"]), m["timeout"])
            res["bleyer"].append(dict(bi=bi, set=label, rec=rec))
    # 4. explicit viscosity at high Bn: its time step, and the wall time to the implicit steady state
    implicit = {bn: rec for bn, rec in res["bingham"]}
    for bn in m["explicit_bn"]:
        rec = run_cavity(R, f"cavity_bingham_bn{bn:g}_explicit", BINGHAM_OPTS,
                         PAPER_SET + ["-cavity_n", str(m["bingham_n"]), "-cavity_bn", f"{bn:g}"] + G0 + ["-viscous_scheme", "explicit",
                          "-max_steps", str(m["explicit_steps"]), "-steady_tol", "0"], m["timeout"])
        s, imp = rec["cavity"], implicit.get(bn)
        t_target = None
        if imp and imp["cavity"].get("steady"):
            t_target = imp["cavity"].get("t_steady") or imp["cavity"].get("t_final")
        per_step = (s.get("wall_seconds") / s["steps"]) if s.get("steps") else None
        extrap = (t_target / s["dt_last"] * per_step) if (t_target and s.get("dt_last") and per_step) else None
        res["explicit"].append(dict(bn=bn, rec=rec, dt=s.get("dt_last"), per_step=per_step, t_target=t_target, extrap=extrap,
                                    implicit_wall=imp["cavity"].get("wall_seconds") if imp else None,
                                    implicit_dt=imp["cavity"].get("dt_last") if imp else None))
    res["figs"] = figures(a, res, out)
    write_tables(res, out)
    return res


def write_tables(res, out):
    L_rows = []
    for n, rec in res["newtonian"]:
        s = rec["cavity"]
        L_rows.append([n, rec["status"], s.get("reference_rms"), s.get("reference_max"), s.get("t_steady"), s.get("steps"),
                       s.get("wall_seconds"), s.get("particle_steps_per_second"), s.get("average_samples"), rec["cmd"]])
    with open(os.path.join(out, "cavity_newtonian.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["N", "status", "ghia_rms", "ghia_max", "t_steady", "steps", "wall_seconds", "particle_steps_per_second", "average_samples", "command"])
        w.writerows(L_rows)
    with open(os.path.join(out, "cavity_bingham.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["series", "Bn", "gamma0", "viscous_scheme", "status", "steady", "t", "steps", "dt_last", "snes_per_step", "ksp_per_step",
                    "wall_seconds", "unyielded_fraction", "mach", "command"])
        for series, key in (("bingham", "bingham"), ("regularisation", "reg")):
            for v, rec in res[key]:
                s = rec["cavity"]
                w.writerow([series, s.get("bingham_number"), s.get("hb_gamma0"), s.get("viscous_scheme"), rec["status"], s.get("steady"),
                            s.get("t_final"), s.get("steps"), s.get("dt_last"), s.get("snes_per_step"), s.get("ksp_per_step"),
                            s.get("wall_seconds"), s.get("unyielded_fraction"), s.get("mach"), rec["cmd"]])
    with open(os.path.join(out, "cavity_bleyer.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["Bi", "set", "status", "steady", "reference_rms", "reference_max", "steps", "picard_fallbacks", "wall_seconds", "unyielded_fraction", "command"])
        for b in res["bleyer"]:
            s = b["rec"]["cavity"]
            w.writerow([b["bi"], b["set"], b["rec"]["status"], s.get("steady"), s.get("reference_rms"), s.get("reference_max"), s.get("steps"),
                        s.get("picard_fallbacks"), s.get("wall_seconds"), s.get("unyielded_fraction"), b["rec"]["cmd"]])


def save_figure(plt, fig, title, out, fn, figs):
    """Title, lay out, write out/fn and list it."""
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(os.path.join(out, fn), dpi=110)
    plt.close(fig)
    figs.append(fn)


def figures(a, res, out):
    plt = None
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    figs = []
    ref = read_reference(GHIA)
    good = [(n, rec) for n, rec in res["newtonian"] if os.path.exists(os.path.join(rec["dir"], "centreline.csv"))]
    if good:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
        for n, rec in good:
            v, h = read_centreline(rec["dir"])
            ax[0].plot([p[1] for p in v], [p[0] for p in v], "-", label=f"N = {n}")
            ax[1].plot([p[0] for p in h], [p[1] for p in h], "-", label=f"N = {n}")
        ax[0].plot([p[3] for p in ref if p[0]], [p[2] for p in ref if p[0]], "ko", ms=4, label="Ghia et al. 1982")
        ax[1].plot([p[1] for p in ref if not p[0]], [p[3] for p in ref if not p[0]], "ko", ms=4, label="Ghia et al. 1982")
        ax[0].set_xlabel("u / U on x = L/2")
        ax[0].set_ylabel("y / L")
        ax[1].set_xlabel("x / L")
        ax[1].set_ylabel("v / U on y = L/2")
        for x in ax:
            x.grid(alpha=0.3)
            x.legend(fontsize=8)
        save_figure(plt, fig, "Lid-driven cavity, Re = 100", out, "cavity_ghia.png", figs)
    bl = [b for b in res["bleyer"] if os.path.exists(os.path.join(b["rec"]["dir"], "centreline.csv"))]
    if bl:
        bis = sorted({b["bi"] for b in bl})
        fig, ax = plt.subplots(1, len(bis), figsize=(3.3 * len(bis), 4.2), squeeze=False)
        for x, bi in zip(ax[0], bis):
            ref = read_reference(BLEYER.format(bi=f"{bi:g}"))
            for b in bl:
                if b["bi"] == bi:
                    v, _ = read_centreline(b["rec"]["dir"])
                    x.plot([p[1] for p in v], [p[0] for p in v], "-", label=b["set"])
            x.plot([p[3] for p in ref[::3]], [p[2] for p in ref[::3]], "ko", ms=3, label="Bleyer et al. 2015")
            x.set_title(f"Bi = {bi:g}")
            x.set_xlabel("u / U on x = L/2")
            x.grid(alpha=0.3)
        ax[0][0].set_ylabel("y / L")
        ax[0][0].legend(fontsize=7)
        save_figure(plt, fig, f"Bingham cavity, creeping flow, N = {MODES[cavity_mode(a)]['bingham_n']}", out, "cavity_bleyer.png", figs)
    runs = [rec for _, rec in res["bingham"] if os.path.exists(os.path.join(rec["dir"], "centreline.csv"))]
    if runs:
        import subprocess
        import sys
        fn = "cavity_bingham_yield.png"
        cmd = [sys.executable, os.path.join(REPO, "scripts", "plot_cavity.py")] + [r["dir"] for r in runs] + ["--out", os.path.join(out, fn)]
        if subprocess.run(cmd).returncode == 0:
            figs.append(fn)
    reg = [(g0, rec) for g0, rec in res["reg"] if os.path.exists(os.path.join(rec["dir"], "centreline.csv"))]
    if reg:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
        for g0, rec in reg:
            v, h = read_centreline(rec["dir"])
            ax[0].plot([p[1] for p in v], [p[0] for p in v], "-", label=f"gd0 = {g0:g}")
            ax[1].plot([p[0] for p in h], [p[1] for p in h], "-", label=f"gd0 = {g0:g}")
        ax[0].set_xlabel("u / U on x = L/2")
        ax[0].set_ylabel("y / L")
        ax[1].set_xlabel("x / L")
        ax[1].set_ylabel("v / U on y = L/2")
        for x in ax:
            x.grid(alpha=0.3)
            x.legend(fontsize=8)
        save_figure(plt, fig, f"Bingham cavity, Bn = {MODES[cavity_mode(a)]['reg_bn']:g}: the regularisation tightened", out, "cavity_regularisation.png", figs)
    return figs


def section(a, res, fig):
    """The cavity section of RESULTS.md, as a list of lines; fig(name) copies a figure and links it."""
    f = L.fmt
    m = MODES[cavity_mode(a)]
    lines = ["## Lid-driven cavity (issue 11)", "",
             "Regenerate this section alone: `/usr/bin/python3 scripts/study.py --mode " + a.mode + " --studies cavity` "
             "(it replaces only this section of docs/RESULTS.md).", "",
             "### Newtonian, Re = 100, against Ghia, Ghia & Shin (1982)", "",
             f"`inputs/cavity.opts -cavity_n N -cavity_reference tests/data/ghia1982_re100.csv`: explicit viscosity, Morris walls, "
             "to steady state, then the centrelines averaged over `-steady_average` more seconds. Deviation "
             "from Ghia's 15 interior points of each table (Tables I and II), in units of the lid speed.", "",
             L.md_table(["N", "status", "RMS deviation", "largest deviation", "steady at t", "steps", "wall (s)", "particle-steps/s", "samples averaged"],
                        [[n, rec["status"], f(rec["cavity"].get("reference_rms"), ".4f"), f(rec["cavity"].get("reference_max"), ".4f"),
                          f(rec["cavity"].get("t_steady"), ".3g"), f(rec["cavity"].get("steps")), f(rec["cavity"].get("wall_seconds"), ".3g"),
                          f(rec["cavity"].get("particle_steps_per_second"), ".3g"), f(rec["cavity"].get("average_samples"))]
                         for n, rec in res["newtonian"]]), ""]
    lines += [fig(x) for x in res["figs"] if x == "cavity_ghia.png"] + [""]
    lines += ["### Bingham, creeping flow", "",
              f"`inputs/cavity-bingham.opts {' '.join(PAPER_SET)} -cavity_n {m['bingham_n']} -cavity_bn Bn` (Bn in the benchmarks' convention, "
              "sqrt(2) tau0 L / (mu U); the implicit step, Newton preset; the paper's operators and the bi-viscosity model).", "",
              L.md_table(["Bn", "gamma0", "status", "steady", "t", "steps", "dt", "Newton its/step", "linear its/step", "wall (s)", "unyielded fraction", "Mach"],
                         [[f(s.get("bingham_number"), ".4g"), f(s.get("hb_gamma0"), ".3g"), rec["status"], s.get("steady"), f(s.get("t_final"), ".3g"),
                           f(s.get("steps")), f(s.get("dt_last")), f(s.get("snes_per_step"), ".3g"), f(s.get("ksp_per_step"), ".3g"),
                           f(s.get("wall_seconds"), ".3g"), f(s.get("unyielded_fraction"), ".3f"), f(s.get("mach"), ".2g")]
                          for _, rec in res["bingham"] for s in [rec["cavity"]]]), ""]
    lines += [fig(x) for x in res["figs"] if x == "cavity_bingham_yield.png"] + [""]
    if res["reg"]:
        prev, rows = None, []
        for g0, rec in res["reg"]:
            ch = profile_change(prev["dir"], rec["dir"]) if prev and os.path.exists(os.path.join(prev["dir"], "centreline.csv")) and \
                os.path.exists(os.path.join(rec["dir"], "centreline.csv")) else None
            s = rec["cavity"]
            rows.append([f(g0, ".3g"), rec["status"], f(s.get("unyielded_fraction"), ".3f"), f(s.get("snes_per_step"), ".3g"),
                         f(s.get("wall_seconds"), ".3g"), f(ch, ".2e") if ch is not None else "-"])
            prev = rec
        lines += [f"The regularisation at Bn = {m['reg_bn']:g}, gamma0 tightened: the largest change of the centreline "
                  "velocities from the previous gamma0 (units of U).", "",
                  L.md_table(["gamma0", "status", "unyielded fraction", "Newton its/step", "wall (s)", "profile change"], rows), ""]
        lines += [fig(x) for x in res["figs"] if x == "cavity_regularisation.png"] + [""]
    if res["bleyer"]:
        lines += ["### Bingham, creeping flow, against Bleyer et al. (2015)", "",
                  f"`inputs/cavity-bingham.opts -cavity_n {m['bingham_n']} -cavity_bn Bn -cavity_reference tests/data/bleyer2015_cavity_biBi.csv "
                  "[set]`, Bn = sqrt(2) Bi: u on the vertical centreline against the 99 interior points of Bleyer et al. (2015), "
                  "Bi = tau0 L / (mu U) (their solution of the unregularised problem by second-order cone programming). "
                  "Sets: `" + " ".join(BLEYER_SETS[0][1]) + "`, `" + " ".join(BLEYER_SETS[1][1]) + "` (the inputs' 2026-12-22 to 24) and `"
                  + " ".join(BLEYER_SETS[2][1]) + "` (the inputs' since 2026-12-24).", "",
                  L.md_table(["Bi", "set", "status", "steady", "RMS deviation", "largest deviation", "steps", "Picard fall-backs", "wall (s)", "unyielded fraction"],
                             [[f(b["bi"], "g"), b["set"], b["rec"]["status"], s.get("steady"), f(s.get("reference_rms"), ".4f"), f(s.get("reference_max"), ".4f"),
                               f(s.get("steps")), f(s.get("picard_fallbacks")), f(s.get("wall_seconds"), ".3g"), f(s.get("unyielded_fraction"), ".3f")]
                              for b in res["bleyer"] for s in [b["rec"]["cavity"]]]), ""]
        lines += [fig(x) for x in res["figs"] if x == "cavity_bleyer.png"] + [""]
    if res["explicit"]:
        lines += ["Explicit viscosity at the same settings: its time step (the viscous limit C_v rho h^2 / mu_max) and the "
                  f"wall time it would need to reach the implicit run's steady state, extrapolated from {m['explicit_steps']} steps "
                  "(EXTRAPOLATED: wall time per step times the steps to that time).", "",
                  L.md_table(["Bn", "explicit dt", "implicit dt", "wall per explicit step (s)", "t to reach", "explicit wall (s), extrapolated", "implicit wall (s)"],
                             [[f(e["bn"], ".4g"), f(e["dt"]), f(e["implicit_dt"]), f(e["per_step"], ".3g"), f(e["t_target"], ".3g"),
                               f(e["extrap"], ".3g"), f(e["implicit_wall"], ".3g")] for e in res["explicit"]]), ""]
    return lines
