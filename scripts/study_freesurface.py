"""The free-surface studies (issue 12), a part of scripts/study.py (`--studies incline dambreak slump`):

incline   a Herschel-Bulkley layer down a 30-degree plane (inputs/incline.opts) at several row counts: the
          relative L2 error against the closed form (the channel's half profile with G = rho0 g sin(alpha)),
          its observed order, the surface speed against the closed form's.
dambreak  Martin & Moyce's water column (inputs/dambreak.opts) at several resolutions: Z(T) against their
          points (tests/data/martin_moyce_1952_n2.csv), the deviation at each point; and a Bingham column
          whose surge slows and stops (-ke_stop).
slump     the Bingham block (inputs/slump.opts) at several tau' = tau0/(rho0 g H0): s/H0 against Pashias et
          al. 1996 (slump regime), the spread and the final height against the shallow-layer deposit (small
          tau'); one case with explicit viscosity (time step and wall time per step against the implicit run).

Every number comes from the runs' summary.json, profile.csv, front.csv, reference.csv and surface.csv.
"""
import csv
import os
import subprocess
import sys

import study_lib as L

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INCLINE_OPTS = os.path.join(REPO, "inputs", "incline.opts")
DAMBREAK_OPTS = os.path.join(REPO, "inputs", "dambreak.opts")
SLUMP_OPTS = os.path.join(REPO, "inputs", "slump.opts")
MM = os.path.join(REPO, "tests", "data", "martin_moyce_1952_n2.csv")
PLOT = os.path.join(REPO, "scripts", "plot_freesurface.py")

# per study mode: smoke runs every path once on tiny cases
MODES = {
    "smoke": dict(incline_n=[4, 6], incline_extra=["-t_final", "0.05", "-steady_tol", "0"],
                  dambreak_n=[6], dambreak_extra=["-t_final", "0.03"], dambreak_bingham_extra=["-t_final", "0.03"],
                  slump_n=6, tau_prime=[0.2], slump_extra=["-max_steps", "40"], explicit_steps=20, timeout=120.0),
    "full": dict(incline_n=[5, 10, 20], incline_extra=["-t_final", "1.5", "-steady_tol", "0"],
                 dambreak_n=[10, 20, 40], dambreak_extra=[], dambreak_bingham_extra=["-t_final", "1"],
                 slump_n=20, tau_prime=[0.05, 0.1, 0.2, 0.3], slump_extra=[], explicit_steps=2000, timeout=7200.0),
}


def run(R, name, options_file, opts, limit, study):
    rec = R.run(name, opts, limit, study, options_file=options_file)
    rec["fs"] = rec.get("summary") or {}
    return rec


def has(rec, fn):
    return os.path.exists(os.path.join(rec["dir"], fn))


def plot(kind, recs, out, fn, extra=()):
    recs = [r for r in recs if has(r, "summary.json")]
    if not recs:
        return []
    cmd = [sys.executable, PLOT, kind] + [r["dir"] for r in recs] + ["--out", os.path.join(out, fn)] + list(extra)
    return [fn] if subprocess.run(cmd).returncode == 0 else []


def study_incline(a, R, out):
    m = MODES[a.mode]
    res = {"runs": [], "figs": []}
    for n in m["incline_n"]:
        res["runs"].append((n, run(R, f"incline_n{n}", INCLINE_OPTS, ["-incline_n", str(n)] + m["incline_extra"], m["timeout"], "incline")))
    # the same with the paper's operators (the scene's default is the accurate set since issue 14)
    res["paper"] = {n: run(R, f"incline_paper_n{n}", INCLINE_OPTS, ["-incline_n", str(n), "-operators", "paper"] + m["incline_extra"],
                           m["timeout"], "incline") for n in m["incline_n"]}
    good = [(n, r) for n, r in res["runs"] if r["fs"].get("err_l2_rel") is not None]
    dx = [r["fs"]["incline_depth"] / (n + 0.5) for n, r in good]
    err = [r["fs"]["err_l2_rel"] for n, r in good]
    res["order"] = L.fit_order(dx, err)[0] if len(good) >= 2 else None
    res["pairwise"] = L.pairwise_orders(dx, err) if len(good) >= 2 else []
    with open(os.path.join(out, "incline.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["rows", "status", "err_l2_rel", "err_linf_rel", "surface_speed", "surface_speed_exact", "steps", "wall_seconds",
                    "particle_steps_per_second", "command"])
        for n, r in res["runs"]:
            s = r["fs"]
            w.writerow([n, r["status"], s.get("err_l2_rel"), s.get("err_linf_rel"), s.get("surface_speed"), s.get("surface_speed_exact"),
                        s.get("steps"), s.get("wall_seconds"), s.get("particle_steps_per_second"), r["cmd"]])
    res["figs"] = plot("incline", [r for _, r in res["runs"] if has(r, "profile.csv")], out, "incline_profile.png")
    return res


def study_dambreak(a, R, out):
    m = MODES[a.mode]
    res = {"runs": [], "bingham": None, "figs": []}
    for n in m["dambreak_n"]:
        res["runs"].append((n, run(R, f"dambreak_n{n}", DAMBREAK_OPTS, ["-dambreak_n", str(n), "-dambreak_reference", MM] + m["dambreak_extra"],
                                   m["timeout"], "dambreak")))
    n0 = m["dambreak_n"][0]
    res["bingham"] = run(R, f"dambreak_bingham_n{n0}", DAMBREAK_OPTS,
                         ["-dambreak_n", str(n0), "-rheology", "bingham", "-hb_k", "1", "-hb_tau0", "100", "-hb_gamma0", "1e-2",
                          "-viscous_scheme", "implicit", "-ke_stop", "1e-3"] + m["dambreak_bingham_extra"], m["timeout"], "dambreak")
    res["points"] = {}
    with open(os.path.join(out, "dambreak.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["n", "T", "Z_reference", "Z", "deviation"])
        for n, r in res["runs"]:
            if not has(r, "reference.csv"):
                continue
            c = L.read_csv_columns(os.path.join(r["dir"], "reference.csv"))
            res["points"][n] = list(zip(c["T"], c["Z_reference"], c["Z"], c["deviation"]))
            for row in res["points"][n]:
                w.writerow([n] + list(row))
    res["figs"] = plot("front", [r for _, r in res["runs"]] + [res["bingham"]], out, "dambreak_front.png", ["--reference", MM])
    return res


def study_slump(a, R, out):
    m = MODES[a.mode]
    res = {"runs": [], "explicit": None, "figs": []}
    for tp in m["tau_prime"]:
        res["runs"].append((tp, run(R, f"slump_tp{tp:g}_n{m['slump_n']}", SLUMP_OPTS,
                                    ["-slump_n", str(m["slump_n"]), "-slump_tau_prime", f"{tp:g}"] + m["slump_extra"], m["timeout"], "slump")))
    # one high-yield-stress case with explicit viscosity for a fixed number of steps: its time step (the
    # viscous limit C_v rho0 h^2 / mu_max, mu_max = k + tau0/gd0) and wall time per step against the implicit run
    tp = max(m["tau_prime"])
    imp = dict(res["runs"])[tp]
    ex = run(R, f"slump_tp{tp:g}_n{m['slump_n']}_explicit", SLUMP_OPTS,
             ["-slump_n", str(m["slump_n"]), "-slump_tau_prime", f"{tp:g}", "-viscous_scheme", "explicit", "-max_steps", str(m["explicit_steps"])],
             m["timeout"], "slump")
    s, si = ex["fs"], imp["fs"]
    per = (s["wall_seconds"] / s["steps"]) if s.get("steps") else None
    per_i = (si["wall_seconds"] / si["steps"]) if si.get("steps") else None
    t_target = si.get("t_rest") if si.get("at_rest") else si.get("t_final")
    res["explicit"] = dict(tp=tp, rec=ex, dt=s.get("dt_last"), per_step=per, implicit_dt=si.get("dt_last"), implicit_per_step=per_i,
                           t_target=t_target, implicit_wall=si.get("wall_seconds"),
                           extrap=(t_target / s["dt_last"] * per) if (t_target and s.get("dt_last") and per) else None)
    with open(os.path.join(out, "slump.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["tau_prime", "status", "at_rest", "t_rest", "slump_ratio", "slump_ratio_pashias", "final_height", "final_height_lubrication",
                    "spread", "spread_lubrication", "floor_end_reached", "steps", "wall_seconds", "particle_steps_per_second", "command"])
        for tp, r in res["runs"]:
            s = r["fs"]
            w.writerow([tp, r["status"], s.get("at_rest"), s.get("t_rest"), s.get("slump_ratio"), s.get("slump_ratio_pashias"), s.get("final_height"),
                        s.get("final_height_lubrication"), s.get("spread"), s.get("spread_lubrication"), s.get("floor_end_reached"), s.get("steps"),
                        s.get("wall_seconds"), s.get("particle_steps_per_second"), r["cmd"]])
    res["figs"] = plot("slump", [r for _, r in res["runs"] if has(r, "surface.csv")], out, "slump_surface.png")
    return res


def section_incline(a, res, fig):
    f = L.fmt
    lines = ["## Incline: a Herschel-Bulkley layer down a plane (issue 12)", "",
             "Regenerate: `/usr/bin/python3 scripts/study.py --mode " + a.mode + " --studies incline`. "
             "`inputs/incline.opts -incline_n N` (30 degrees, h = 0.25 m, k 0.5, n 0.5, tau0 0.245 Pa: plug depth h/5; implicit "
             "Newton), against the closed form: the channel's half profile with G = rho0 g sin(alpha), zero shear at the surface. "
             "The viscous term sums over the neighbours that exist (the missing half of the support is the stress-free "
             "surface, as the symmetric half of the channel is); under this surface the fluid is a plug, so the shear rate "
             "read low by the truncated support does not matter there. Operators: the scene's default, the accurate set "
             "(docs/OPERATORS.md; no background pressure under a free surface), and `-operators paper` for comparison.", "",
             L.md_table(["rows", "status", "L2 error", "Linf error", "surface speed", "closed form", "steps", "wall (s)", "particle-steps/s",
                         "L2 error, `-operators paper`"],
                        [[n, r["status"], f(s.get("err_l2_rel"), ".4f"), f(s.get("err_linf_rel"), ".4f"), f(s.get("surface_speed"), ".4f"),
                          f(s.get("surface_speed_exact"), ".4f"), f(s.get("steps")), f(s.get("wall_seconds"), ".3g"),
                          f(s.get("particle_steps_per_second"), ".3g"), f(res.get("paper", {}).get(n, {}).get("fs", {}).get("err_l2_rel"), ".4f")]
                         for n, r in res["runs"] for s in [r["fs"]]]), ""]
    if res.get("order") is not None:
        lines += [f"Observed order (least squares over the resolutions): {res['order']:.2f}; pairwise: "
                  + ", ".join(f(o, ".2f") for o in res["pairwise"]) + ".", ""]
    lines += [fig(x) for x in res["figs"]] + [""]
    return lines


def section_dambreak(a, res, fig):
    f = L.fmt
    lines = ["## Dam break against Martin & Moyce (1952) (issue 12)", "",
             "Regenerate: `/usr/bin/python3 scripts/study.py --mode " + a.mode + " --studies dambreak`. "
             "`inputs/dambreak.opts -dambreak_n N -dambreak_reference tests/data/martin_moyce_1952_n2.csv` (water, a = 0.1 m, "
             "n^2 = 2, explicit viscosity). Deviation Z - Z_measured at each of their points:", ""]
    ns = sorted(res["points"])
    if ns:
        T = [p[0] for p in res["points"][ns[0]]]
        rows = []
        for q, t in enumerate(T):
            row = [f(t, ".3g"), f(res["points"][ns[0]][q][1], ".3g")]
            for n in ns:
                pts = {p[0]: p for p in res["points"][n]}
                row.append(f(pts[t][3], "+.3f") if t in pts else "-")
            rows.append(row)
        lines += [L.md_table(["T", "Z measured"] + [f"dZ, n = {n}" for n in ns], rows), ""]
    def excess(s):
        e, e0 = s.get("energy_excess_max"), s.get("elastic_energy_initial")
        return f(e / e0, ".3f") if e is not None and e0 else "-"
    lines += ["The offset T0 is the delay of the run's clock that fits their points best (summary.json "
              "`reference_shift_T`; a release that took time in the experiment: their gate), the RMS after it "
              "`reference_rms_shifted`. The energy excess is the largest excess of the kinetic and elastic energy gained over "
              "the work of gravity on the flow, in units of the elastic energy of the column's initial compression E0 "
              "(`energy_excess_max` / `elastic_energy_initial`), which a fluid that dissipates keeps at or below 0 up to the "
              "discretisation's error.", "",
              L.md_table(["n", "status", "RMS deviation", "largest", "offset T0", "RMS after the offset", "energy excess / E0",
                          "steps", "wall (s)", "particle-steps/s"],
                         [[n, r["status"], f(s.get("reference_rms"), ".3f"), f(s.get("reference_max"), ".3f"),
                           f(s.get("reference_shift_T"), ".3f"), f(s.get("reference_rms_shifted"), ".3f"), excess(s), f(s.get("steps")),
                           f(s.get("wall_seconds"), ".3g"), f(s.get("particle_steps_per_second"), ".3g")]
                          for n, r in res["runs"] for s in [r["fs"]]]), ""]
    b = res["bingham"]["fs"] if res.get("bingham") else {}
    if b:
        lines += [f"A Bingham column (k 1 Pa s, tau0 100 Pa, implicit): {res['bingham']['status']}, at rest {b.get('at_rest')} at t = "
                  f"{f(b.get('t_rest'), '.3g')} s, front Z = {f(b.get('front_Z'), '.3f')} (the surge slows and stops).", ""]
    lines += [fig(x) for x in res["figs"]] + [""]
    return lines


def section_slump(a, res, fig):
    f = L.fmt
    lines = ["## Slump of a Bingham block (issue 12)", "",
             "Regenerate: `/usr/bin/python3 scripts/study.py --mode " + a.mode + " --studies slump`. "
             "`inputs/slump.opts -slump_tau_prime TP` (plane strain, H0 = D0 = 0.1 m, k 1 Pa s, gd0 1e-2, implicit; at rest below "
             "1e-3 of the peak kinetic energy). Pashias et al. 1996: s/H0 = 1 - 2 tau' (1 - ln(2 tau')); the shallow-layer "
             "deposit (small tau'): h = sqrt(2 tau0 (R - |x|) / (rho0 g)), R from the area.", "",
             L.md_table(["tau'", "status", "at rest (t)", "s/H0", "Pashias", "final height", "shallow-layer h(0)", "spread", "shallow-layer spread",
                         "floor end reached", "steps", "wall (s)"],
                        [[f(tp, ".3g"), r["status"], f(s.get("t_rest"), ".3g"), f(s.get("slump_ratio"), ".3f"), f(s.get("slump_ratio_pashias"), ".3f"),
                          f(s.get("final_height"), ".4f"), f(s.get("final_height_lubrication"), ".4f"), f(s.get("spread"), ".4f"),
                          f(s.get("spread_lubrication"), ".4f"), s.get("floor_end_reached"), f(s.get("steps")), f(s.get("wall_seconds"), ".3g")]
                         for tp, r in res["runs"] for s in [r["fs"]]]), ""]
    e = res["explicit"]
    if e:
        lines += [f"Explicit viscosity at tau' = {e['tp']:g}: dt {f(e['dt'])} against the implicit {f(e['implicit_dt'])}; wall per step "
                  f"{f(e['per_step'], '.3g')} s against {f(e['implicit_per_step'], '.3g')} s; to the implicit run's rest time "
                  f"{f(e['t_target'], '.3g')} s it would need {f(e['extrap'], '.3g')} s (EXTRAPOLATED from {e['rec']['fs'].get('steps')} steps) "
                  f"against the implicit {f(e['implicit_wall'], '.3g')} s.", ""]
    lines += [fig(x) for x in res["figs"]] + [""]
    return lines


SECTIONS = {"incline": section_incline, "dambreak": section_dambreak, "slump": section_slump}
STUDIES = {"incline": study_incline, "dambreak": study_dambreak, "slump": study_slump}
OUTPUTS = {"incline": ["incline.csv", "incline_profile.png"], "dambreak": ["dambreak.csv", "dambreak_front.png"],
           "slump": ["slump.csv", "slump_surface.png"]}

