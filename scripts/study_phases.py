#!/usr/bin/env python3
"""Tables of scripts/bench_phases.sh: particle-steps per second, time by hbsph event (from -log_view),
nonlinear/linear iterations and the parallel efficiency T1 / (N TN), for each viscous scheme.

  study_phases.py DIR    (DIR holds <scheme>_np<N>/summary.json and <scheme>_np<N>.log_view.txt)
Prints the tables and writes DIR/phases.csv and DIR/phases.md."""
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study_lib as L  # noqa: E402

EVENTS = ["Partition", "Migrate", "HaloBuild", "HaloUpdate", "NeighbourSearch", "EOSWallPressure", "DensityGradient",
          "Continuity", "PressureForce", "OperatorGeometry", "ShearRateMuEff", "ViscExplicit", "ViscResidual", "ViscMatrix", "ViscSolve",
          "Output", "Report"]
NOTE = ("Event times are PETSc's maxima over ranks, summed over stages, and inclusive: ViscSolve contains the "
        "ViscResidual, ViscMatrix and ShearRateMuEff calls (and their HaloUpdates) made inside the nonlinear solve, "
        "so the column does not add up to the total.")


def main(d):
    runs = {}
    for name in sorted(os.listdir(d)):
        m = re.match(r"^(\w+?)_np(\d+)$", name)
        if not m or not os.path.isdir(os.path.join(d, name)):
            continue
        s = L.read_summary(os.path.join(d, name))
        logf = os.path.join(d, name + ".log_view.txt")
        log = None
        if os.path.exists(logf):
            with open(logf) as f:
                log = L.parse_log_view(f.read())
        runs[(m.group(1), int(m.group(2)))] = (s, log)
    if not runs:
        print(f"study_phases: no runs in {d}")
        return 1
    schemes = sorted({k[0] for k in runs})
    nps = sorted({k[1] for k in runs})
    cols = [(sc, n) for sc in schemes for n in nps if (sc, n) in runs]
    f = L.fmt
    md = []
    head = ["", *[f"{sc} np={n}" for sc, n in cols]]
    s0 = next(iter(runs.values()))[0] or {}
    md.append(f"ny = {s0.get('ny')}, {s0.get('n_total')} particles ({s0.get('n_fluid')} fluid).")
    md.append("")

    def row(label, fn):
        return [label] + [fn(*runs[c]) for c in cols]
    summary_rows = [
        row("status", lambda s, lg: (s or {}).get("status", "no summary")),
        row("stop reason", lambda s, lg: (s or {}).get("stop_reason", "")),
        row("steps", lambda s, lg: (s or {}).get("steps")),
        row("time loop wall (s)", lambda s, lg: f((s or {}).get("wall_seconds"), ".4g")),
        row("particle-steps/s", lambda s, lg: f((s or {}).get("particle_steps_per_second"), ".4g")),
        row("particle-steps/s per core", lambda s, lg: f((s or {}).get("particle_steps_per_second") / s["ranks"]
                                                         if s and s.get("particle_steps_per_second") and s.get("ranks") else None, ".4g")),
        row("dt (s)", lambda s, lg: f((s or {}).get("dt_last"), ".3g")),
        row("snes its/step", lambda s, lg: f((s or {}).get("snes_per_step"), ".3g")),
        row("ksp its/step", lambda s, lg: f((s or {}).get("ksp_per_step"), ".3g")),
        row("log_view total (s)", lambda s, lg: f(lg["total_time"] if lg else None, ".4g")),
    ]
    eff_rows = []
    for sc in schemes:
        if (sc, 1) not in runs:
            continue
        t1 = (runs[(sc, 1)][0] or {}).get("wall_seconds")
        for n in nps:
            if n == 1 or (sc, n) not in runs:
                continue
            tn = (runs[(sc, n)][0] or {}).get("wall_seconds")
            eff = t1 / (n * tn) if t1 and tn else None
            eff_rows.append([sc, n, f(t1, ".4g"), f(tn, ".4g"), f(t1 / tn if t1 and tn else None, ".3g"), f(eff, ".3f")])
    ev_rows = []
    for e in EVENTS:
        vals = []
        any_nonzero = False
        for c in cols:
            s, lg = runs[c]
            if not lg:
                vals.append("-")
                continue
            t = L.event_times(lg, [e])[e]
            tot = lg["total_time"] or 0
            any_nonzero |= t > 0
            vals.append(f"{t:.3g} s ({100 * t / tot:.1f}%)" if tot else f"{t:.3g} s")
        if any_nonzero:
            ev_rows.append([e] + vals)
    md += [md_table(head, summary_rows), "", "Parallel efficiency T1 / (N TN) of the time loop:", "",
           md_table(["scheme", "N", "T1 (s)", "TN (s)", "speed-up", "efficiency"], eff_rows), "",
           "Time by phase (percent of the run's total time):", "", md_table(head, ev_rows), "", NOTE]
    core = None
    core_file = os.path.join(d, "core.txt")
    if os.path.exists(core_file):
        with open(core_file) as fc:
            core = L.parse_core_limits(fc.read())
    tp_rows, final = throughput_rows(runs, cols, core)
    load_file = os.path.join(d, "load.txt")
    if os.path.exists(load_file):
        with open(load_file) as fl:
            md += ["", f"Load average of this {os.cpu_count()}-core machine (1, 5, 15 min) when the benchmark started: "
                   f"{fl.read().strip()} (other jobs share the cores: times above about 1 per core are inflated)."]
    if core:
        md += ["", "This core's limits (`build/tests/bench_core`, best of 5, this build's flags): "
               + ", ".join(f"{k} {v:.3g}" for k, v in core.items()), ""]
    md += ["", "Throughput per phase (TimeLoop stage; particle-steps/s per core = n_total x steps / (phase time x ranks), "
           "the rate of a step made of this phase alone; shares of this core's limits from the per-pair estimates "
           "of study_lib.pair_costs: flop rate, DRAM bandwidth for the streamed list index and F, indexed neighbour accesses, "
           "square roots):", "",
           md_table(["run", "phase", "ms/step", "particle-steps/s/core", "pairs/s/core", "flop", "stream", "gather", "sqrt"], tp_rows)]
    text = "\n".join(md)
    print(text)
    # The last lines: one figure per phase, from the run on the fewest ranks of each scheme.
    for line in final:
        print(line)
    with open(os.path.join(d, "phases.md"), "w") as fo:
        fo.write(text + "\n")
    with open(os.path.join(d, "phases.csv"), "w") as fo:
        fo.write("scheme,ranks,event,time_seconds,total_seconds\n")
        for c in cols:
            s, lg = runs[c]
            if lg:
                for e, t in L.event_times(lg, EVENTS).items():
                    fo.write(f"{c[0]},{c[1]},{e},{t:.6g},{lg['total_time']}\n")
    return 0


def throughput_rows(runs, cols, core):
    f = L.fmt
    rows, final, done = [], [], set()
    for c in sorted(cols, key=lambda c: (c[1], c[0])):
        s, lg = runs[c]
        if not s or not lg:
            continue
        for r in L.phase_throughput(s, lg, core):
            rows.append([f"{c[0]} np={c[1]}", r["phase"], f(r["ms_per_step"], ".3g"), f(r["particle_steps_per_s_per_core"], ".3g"),
                         f(r.get("pairs_per_s_per_core"), ".3g"), f(r.get("flop_share"), ".1%"), f(r.get("stream_share"), ".1%"),
                         f(r.get("gather_share"), ".1%"), f(r.get("sqrt_share"), ".1%")])
            if r["phase"] not in done:
                done.add(r["phase"])
                final.append(f"{r['phase']} particle_steps_per_s_per_core {r['particle_steps_per_s_per_core']:.4g}")
    return rows, final


def md_table(header, rows):
    out = ["| " + " | ".join(str(h) for h in header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "results/bench_phases"))
