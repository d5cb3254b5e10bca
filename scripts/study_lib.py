"""Pure helpers of the hbsph studies (scripts/study.py, scripts/bench_phases.sh): reading what a run
writes (summary.json, profile.csv, error_history.csv, the progress lines on stdout, PETSc's -log_view
event table), the exact Poiseuille profile of PHYSICS.md, convergence-order fits and the
work-precision interpolation. No numbers of results live here: everything is computed from runs.

Tested by tests/study/test_study.py. Only the standard library and numpy.
"""
import csv
import json
import math
import os
import re

# ----------------------------------------------------------------------------------------------------
# Reading a run's files


def read_summary(path):
    """summary.json of a run (a file or the run's directory) as a dict; None if it is missing or
    truncated (a run killed before it wrote its report)."""
    if os.path.isdir(path):
        path = os.path.join(path, "summary.json")
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def read_csv_columns(path):
    """A CSV file with a header row as {column: list of floats} (empty values and 'nan' become nan)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header = [h.strip() for h in rows[0]]
    cols = {h: [] for h in header}
    for r in rows[1:]:
        if not r or all(not v.strip() for v in r):
            continue
        if len(r) != len(header):
            raise ValueError(f"{path}: row of {len(r)} values under a header of {len(header)}")
        for h, v in zip(header, r):
            v = v.strip()
            cols[h].append(float(v) if v and v.lower() not in ("null", "none") else float("nan"))
    return cols


def read_profile(path):
    """profile.csv (one row per fluid particle) as {column: numpy array}."""
    import numpy as np
    if os.path.isdir(path):
        path = os.path.join(path, "profile.csv")
    return {k: np.asarray(v, dtype=float) for k, v in read_csv_columns(path).items()}


def read_error_history(path):
    """error_history.csv (wall_seconds,t,err_l2_rel) as three lists."""
    if os.path.isdir(path):
        path = os.path.join(path, "error_history.csv")
    c = read_csv_columns(path)
    return c["wall_seconds"], c["t"], c["err_l2_rel"]


_PROGRESS = re.compile(
    r"^step\s+(?P<step>\d+)\s+t\s+(?P<t>\S+)\s+dt\s+(?P<dt>\S+)\s+wall\s+(?P<wall>\S+)\s+s\s+steps/s\s+(?P<sps>\S+)"
    r"\s+(?:err_l2\s+(?P<err>\S+)|ke\s+(?P<ke>\S+))(?:\s+rate\s+(?P<rate>\S+))?(?:\s+snes/step\s+(?P<snes>\S+)\s+ksp/step\s+(?P<ksp>\S+))?")


def parse_progress(text):
    """The progress lines hbsph prints on stdout ('step N  t ..  dt ..  wall .. s  steps/s ..  err_l2 ..
    rate .. [snes/step .. ksp/step ..]', with 'ke ..' (the kinetic energy) instead of the error in a scene
    without an exact or reference solution) as a list of dicts. This is how a run that was stopped by a
    timeout (and so wrote no report) is still read: its error against wall time up to the stop."""
    out = []
    for line in text.splitlines():
        m = _PROGRESS.match(line.strip())
        if not m:
            continue
        g = m.groupdict()

        def num(key):
            v = g.get(key)
            if v is None or v == "n/a":
                return None
            try:
                return float(v)
            except ValueError:
                return None
        out.append({"step": int(g["step"]), "t": num("t"), "dt": num("dt"), "wall": num("wall"),
                    "steps_per_s": num("sps"), "err_l2": num("err"), "ke": num("ke"), "rate": num("rate"),
                    "snes_per_step": num("snes"), "ksp_per_step": num("ksp")})
    return out


# ----------------------------------------------------------------------------------------------------
# PETSc -log_view

_EVENT_ROW = re.compile(
    r"^(?P<name>\S+)\s+(?P<count>\d+)\s+(?P<count_ratio>[\d.]+)\s+(?P<time>[\d.eE+-]+)\s+(?P<time_ratio>[\d.eE+-]+)"
    r"\s+(?P<flop>[\d.eE+-]+)\s+(?P<flop_ratio>[\d.eE+-]+)\s+(?P<mess>[\d.eE+-]+)\s+(?P<avglen>[\d.eE+-]+)"
    r"\s+(?P<reduct>[\d.eE+-]+)\s+(?P<gT>\d+)\s+(?P<gF>\d+)\s+(?P<gM>\d+)\s+(?P<gL>\d+)\s+(?P<gR>\d+)"
    r"\s+(?P<sT>\d+)\s+(?P<sF>\d+)\s+(?P<sM>\d+)\s+(?P<sL>\d+)\s+(?P<sR>\d+)\s+(?P<mflops>\d+)\s*$")
_STAGE_HDR = re.compile(r"^--- Event Stage (\d+): (.+?)\s*$")
_STAGE_SUM = re.compile(r"^\s*(\d+):\s+(.+?):\s+([\d.eE+-]+)\s+([\d.]+)%")
_TOTAL_TIME = re.compile(r"^Time \(sec\):\s+([\d.eE+-]+)")


def parse_log_view(text):
    """PETSc's -log_view report (ASCII) as a dict:
      total_time: the 'Time (sec):' max over ranks
      stages: {stage name: time}   (from 'Summary of Stages')
      events: {stage name: {event: {count, time, time_ratio, flop, mess, reduct, pct_stage}}}
    Event times are maxima over ranks and inclusive (a nested event's time is also in its parent's)."""
    res = {"total_time": None, "stages": {}, "events": {}}
    stage = None
    in_stage_summary = False
    for line in text.splitlines():
        m = _TOTAL_TIME.match(line)
        if m and res["total_time"] is None:
            res["total_time"] = float(m.group(1))
            continue
        if line.startswith("Summary of Stages"):
            in_stage_summary = True
            continue
        if in_stage_summary:
            m = _STAGE_SUM.match(line)
            if m:
                res["stages"][m.group(2).strip()] = float(m.group(3))
                continue
            if line.strip().startswith("Avg") or not line.strip():
                continue
            in_stage_summary = False
        m = _STAGE_HDR.match(line.strip())
        if m:
            stage = m.group(2)
            res["events"].setdefault(stage, {})
            continue
        if line.startswith("Object Type"):
            stage = None
            continue
        if stage is None:
            continue
        m = _EVENT_ROW.match(line)
        if m:
            g = m.groupdict()
            res["events"][stage][g["name"]] = {
                "count": int(g["count"]), "time": float(g["time"]), "time_ratio": float(g["time_ratio"]),
                "flop": float(g["flop"]), "mess": float(g["mess"]), "reduct": float(g["reduct"]),
                "pct_stage": int(g["sT"])}
    return res


def event_times(log, events, stages=None):
    """{event: time summed over the given stages (all stages if None)} for the named events (0 if absent)."""
    out = {}
    for e in events:
        tot = 0.0
        for st, evs in log["events"].items():
            if stages is not None and st not in stages:
                continue
            if e in evs:
                tot += evs[e]["time"]
        out[e] = tot
    return out


# ----------------------------------------------------------------------------------------------------
# Throughput per phase (scripts/bench_phases.sh)

# Each phase: (name printed, -log_view event, the rows its pair loop runs over: all owned, fluid, wall; or
# None for no pair loop). Event times are inclusive (a pair loop's own halo updates are in it).
PHASES_EXPLICIT = [("neighbour_search", "NeighbourSearch", "all"), ("eos_wall", "EOSWallPressure", "wall"),
                   ("density_gradient", "DensityGradient", "fluid"), ("continuity", "Continuity", "fluid"),
                   ("pressure", "PressureForce", "fluid"), ("operator_geometry", "OperatorGeometry", "fluid"),
                   ("shear_rate", "ShearRateMuEff", "fluid"), ("viscous_explicit", "ViscExplicit", "fluid"), ("halo", "HaloUpdate", None)]
PHASES_IMPLICIT = [("visc_residual", "ViscResidual", "fluid"), ("visc_matrix", "ViscMatrix", "fluid"),
                   ("visc_solve", "ViscSolve", None)]
# The physics pair loops of an explicit step (what the issue calls the explicit terms).
EXPLICIT_TERMS = ["EOSWallPressure", "DensityGradient", "Continuity", "PressureForce", "OperatorGeometry", "ShearRateMuEff", "ViscExplicit"]

# Estimated work per pair of each pair loop in dimension d, counted from the source (src/neighbours.c,
# eos_wall.c, continuity.c, pressure.c, rheology.c, viscous.c, viscous_solver.c): floating-point
# operations, square roots, bytes streamed (the list index, 4 B, and the cached kernel factor F, 8 B),
# bytes read from neighbour j's fields (8 B per real) and the number of those fields (a position or a
# velocity is one access of d reals): the indexed accesses bench_core's gather rate is measured in.
def pair_costs(d):
    return {
        "neighbour_search": {"flop": 3 * d + 5, "sqrt": 1, "stream": 12, "gather_bytes": 8 * d, "gathers": 1},  # x
        "eos_wall": {"flop": 3 * d + 12, "sqrt": 1, "stream": 12, "gather_bytes": 8 * d + 24, "gathers": 4},  # kind x p rho
        "density_gradient": {"flop": 5 * d + 2 * d * d + 1, "sqrt": 0, "stream": 12, "gather_bytes": 8 * d + 24, "gathers": 4},  # kind x vol rho
        "continuity": {"flop": 8 * d + 7, "sqrt": 0, "stream": 12, "gather_bytes": 24 * d + 24, "gathers": 6},  # x u vol kind rho gradrho
        "pressure": {"flop": 3 * d + 3, "sqrt": 0, "stream": 12, "gather_bytes": 8 * d + 16, "gathers": 3},  # x mass prho2
        # the operator options' gradient matrix and normalisation (src/operators.c; not with the paper's)
        "operator_geometry": {"flop": 2 * d * d + 3 * d + 12, "sqrt": 0, "stream": 12, "gather_bytes": 8 * d + 40, "gathers": 5},  # x kind vol mass rho
        "shear_rate": {"flop": 4 * d + 2 * d * d, "sqrt": 0, "stream": 12, "gather_bytes": 16 * d + 16, "gathers": 4},  # x vol kind u
        "viscous_explicit": {"flop": 5 * d + 11, "sqrt": 0, "stream": 12, "gather_bytes": 16 * d + 32, "gathers": 6},  # x kind mu mass rho u
        "visc_residual": {"flop": 9 * d + 11 + 2 * d * d, "sqrt": 0, "stream": 24, "gather_bytes": 32 * d + 48, "gathers": 10},  # shear rate + viscous term
        "visc_matrix": {"flop": 2 * d + 13, "sqrt": 0, "stream": 12 + 8 * d, "gather_bytes": 8 * d + 40, "gathers": 6},
    }


_CORE = re.compile(r"^core (\w+) ([\d.eE+-]+)")


def parse_core_limits(text):
    """bench_core's lines 'core <name> <value> <unit>' as {name: value}."""
    out = {}
    for line in text.splitlines():
        m = _CORE.match(line.strip())
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


def phase_throughput(summary, log, core=None, stage="TimeLoop"):
    """Per phase of one run: time per step, particle-steps per second per core (n_total steps / (phase
    time x ranks): the rate the whole step would have if it were only this phase), pairs per second per
    core, and, with the core's limits, the estimated share of peak flop rate, of DRAM bandwidth (by the
    streamed list index and kernel factor) and of the rate of indexed neighbour accesses (pair_costs). Event times are the TimeLoop stage's maxima over ranks. Returns a list of
    dicts, the explicit terms' sum and the whole step last."""
    steps, ranks, n = summary["steps"], summary["ranks"], summary["n_total"]
    pairs_all = summary.get("neighbour_pairs") or 0
    pairs_fluid = summary.get("fluid_neighbour_pairs") or 0
    rows_pairs = {"all": pairs_all, "fluid": pairs_fluid, "wall": pairs_all - pairs_fluid, None: 0}
    costs = pair_costs(summary["dim"])
    evs = log["events"].get(stage, {}) if log else {}
    out = []
    for name, ev, rows in PHASES_EXPLICIT + PHASES_IMPLICIT:
        if ev not in evs or evs[ev]["time"] <= 0 or steps <= 0:
            continue
        t, calls = evs[ev]["time"], evs[ev]["count"]
        r = {"phase": name, "event": ev, "time": t, "calls": calls, "ms_per_step": 1e3 * t / steps,
             "particle_steps_per_s_per_core": n * steps / (t * ranks)}
        if rows is not None and rows_pairs[rows] > 0:
            # neighbour_search counts list builds and kernel updates; the other loops one pass per call
            passes = steps if name == "neighbour_search" else calls
            pps = rows_pairs[rows] * passes / (t * ranks)
            r["pairs_per_s_per_core"] = pps
            c = costs.get(name)
            if c and core:
                if core.get("flops_per_s"):
                    r["flop_share"] = pps * c["flop"] / core["flops_per_s"]
                if core.get("triad_dram_bytes_per_s"):  # the list index and F: arrays far larger than the caches
                    r["stream_share"] = pps * c["stream"] / core["triad_dram_bytes_per_s"]
                if core.get("gathers_per_s"):
                    r["gather_share"] = pps * c["gathers"] / core["gathers_per_s"]
                if core.get("sqrt_per_s") and c["sqrt"]:
                    r["sqrt_share"] = pps * c["sqrt"] / core["sqrt_per_s"]
        out.append(r)
    terms = sum(evs[e]["time"] for e in EXPLICIT_TERMS if e in evs)
    if terms > 0 and summary.get("viscous_scheme") == "explicit":
        out.append({"phase": "explicit_terms", "event": "+".join(EXPLICIT_TERMS), "time": terms, "calls": steps,
                    "ms_per_step": 1e3 * terms / steps, "particle_steps_per_s_per_core": n * steps / (terms * ranks)})
    cpu = summary.get("cpu_seconds")
    if cpu and steps > 0:  # the whole step by the CPU time of the busiest rank: robust to other jobs on the cores
        out.append({"phase": f"{summary.get('viscous_scheme', '')}_step_cpu", "event": "time loop (CPU time)", "time": cpu,
                    "calls": steps, "ms_per_step": 1e3 * cpu / steps, "particle_steps_per_s_per_core": n * steps / (cpu * ranks)})
    pss = summary.get("particle_steps_per_second")
    if pss:
        out.append({"phase": f"{summary.get('viscous_scheme', '')}_step", "event": "time loop", "time": summary.get("wall_seconds"),
                    "calls": steps, "ms_per_step": 1e3 * summary["wall_seconds"] / steps if summary.get("wall_seconds") else None,
                    "particle_steps_per_s_per_core": pss / ranks})
    return out


# ----------------------------------------------------------------------------------------------------
# The exact steady profile (PHYSICS.md, "The benchmark")


def exact_params(rheology, k, n, tau0):
    """(k, n, tau0) of the ideal model the run's rheology stands for, as the scene's exact solution does."""
    if rheology == "newtonian":
        return k, 1.0, 0.0
    if rheology == "bingham":
        return k, 1.0, tau0
    if rheology == "power_law":
        return k, n, 0.0
    return k, n, tau0


def poiseuille_exact(y, H, G, k, n, tau0):
    """Exact steady velocity of plane Poiseuille flow of a Herschel-Bulkley fluid at heights y."""
    import numpy as np
    y = np.asarray(y, dtype=float)
    y0 = tau0 / G
    if y0 >= H / 2:
        return np.zeros_like(y)
    a = n / (n + 1.0) * (G / k) ** (1.0 / n)
    e = (n + 1.0) / n
    s = np.abs(y - H / 2)
    umax = a * (H / 2 - y0) ** e
    return np.where(s >= y0, a * ((H / 2 - y0) ** e - np.clip(s - y0, 0, None) ** e), umax)


def poiseuille_umax(H, G, k, n, tau0):
    y0 = tau0 / G
    if y0 >= H / 2:
        return 0.0
    return n / (n + 1.0) * (G / k) ** (1.0 / n) * (H / 2 - y0) ** ((n + 1.0) / n)


def relative_errors(u, uex):
    """Relative L2 and Linf errors as hbsph defines them (None when the exact flow is zero)."""
    import numpy as np
    u, uex = np.asarray(u, float), np.asarray(uex, float)
    den2 = float(np.sum(uex ** 2))
    if den2 <= 0:
        return None, None
    l2 = math.sqrt(float(np.sum((u - uex) ** 2)) / den2)
    linf = float(np.max(np.abs(u - uex))) / float(np.max(np.abs(uex)))
    return l2, linf


# ----------------------------------------------------------------------------------------------------
# Fits and interpolation


def fit_order(dx, err):
    """Least-squares fit of log err = log C + p log dx: returns (p, C). Needs two or more points with
    positive values."""
    pts = [(math.log(h), math.log(e)) for h, e in zip(dx, err) if h and e and h > 0 and e > 0]
    if len(pts) < 2:
        return None, None
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    if sxx == 0:
        return None, None
    p = sum((a - mx) * (b - my) for a, b in pts) / sxx
    return p, math.exp(my - p * mx)


def pairwise_orders(dx, err):
    """Orders between consecutive resolutions, log(e_i/e_{i+1}) / log(dx_i/dx_{i+1}), in the given order."""
    out = []
    for i in range(len(dx) - 1):
        h0, h1, e0, e1 = dx[i], dx[i + 1], err[i], err[i + 1]
        if h0 and h1 and e0 and e1 and h0 > 0 and h1 > 0 and e0 > 0 and e1 > 0 and h0 != h1:
            out.append(math.log(e0 / e1) / math.log(h0 / h1))
        else:
            out.append(None)
    return out


def time_to_error(wall, err, target):
    """Wall time at which an error history first reaches err <= target: linear interpolation of wall
    time in log(err) between the last point above and the first point at or below the target. None
    if the history never gets there (non-finite errors are skipped)."""
    prev = None
    for w, e in zip(wall, err):
        if w is None or e is None or not (math.isfinite(w) and math.isfinite(e)) or e <= 0:
            continue
        if e <= target:
            if prev is None:
                return w
            w0, e0 = prev
            if e0 == e:
                return w
            f = (math.log(e0) - math.log(target)) / (math.log(e0) - math.log(e))
            return w0 + f * (w - w0)
        prev = (w, e)
    return None


def interp_monotone(xs, ys, x):
    """Linear interpolation of y at x over increasing xs (clamped at the ends); None for no data."""
    pts = [(a, b) for a, b in zip(xs, ys) if a is not None and b is not None and math.isfinite(a) and math.isfinite(b)]
    if not pts:
        return None
    if x <= pts[0][0]:
        return pts[0][1]
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        if x0 <= x <= x1:
            return y0 if x1 == x0 else y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    return pts[-1][1]


def wall_rate(wall, t, skip_first=1):
    """Wall seconds per simulated second over a history (least-squares slope of wall against t,
    leaving out the first skip_first points, which hold the start-up). None without two points."""
    pts = [(a, b) for a, b in zip(t, wall) if a is not None and b is not None][skip_first:]
    if len(pts) < 2:
        return None
    n = len(pts)
    mt = sum(p[0] for p in pts) / n
    mw = sum(p[1] for p in pts) / n
    stt = sum((p[0] - mt) ** 2 for p in pts)
    if stt <= 0:
        return None
    return sum((a - mt) * (b - mw) for a, b in pts) / stt


# ----------------------------------------------------------------------------------------------------
# Yielded region


def yielded_mask(gammadot, gamma0):
    """Particles with gammadot > gamma0 are yielded (the regularisation's switch)."""
    import numpy as np
    return np.asarray(gammadot, float) > gamma0


def row_keys(y, dx=None):
    """Row index of each particle: y / dx rounded (particles drift a little off their rows), or the
    distinct y values (to 1e-9) without dx."""
    import numpy as np
    y = np.asarray(y, float)
    if dx:
        return np.round(y / dx).astype(int)
    return np.round(y, 9)


def row_means(y, *cols, dx=None):
    """(row y, column means...) over the particles of each row, sorted by y."""
    import numpy as np
    y = np.asarray(y, float)
    keys = row_keys(y, dx)
    ks = np.unique(keys)
    res = [np.array([np.mean(y[keys == k]) for k in ks])]
    for c in cols:
        c = np.asarray(c, float)
        res.append(np.array([np.mean(c[keys == k]) for k in ks]))
    return res


def unyielded_band(y, gammadot, gamma0, H, dx=None):
    """(y_low, y_high) of the unyielded rows around the centreline (the plug), or None if the centreline
    row is yielded; the band is the contiguous run of rows whose median shear rate is at most gamma0,
    containing the row nearest y = H/2."""
    import numpy as np
    y = np.asarray(y, float)
    g = np.asarray(gammadot, float)
    keys = row_keys(y, dx)
    ks = np.unique(keys)
    ry = np.array([np.mean(y[keys == k]) for k in ks])
    yielded = np.array([np.median(g[keys == k]) > gamma0 for k in ks])
    i = int(np.argmin(np.abs(ry - H / 2)))
    if yielded[i]:
        return None
    lo = hi = i
    while lo - 1 >= 0 and not yielded[lo - 1]:
        lo -= 1
    while hi + 1 < len(ks) and not yielded[hi + 1]:
        hi += 1
    return float(ry[lo]), float(ry[hi])


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


def fmt(v, spec=".3g", none="-"):
    """A number for a table (none for missing)."""
    if v is None:
        return none
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return str(v)
    try:
        if not math.isfinite(v):
            return str(v)
    except TypeError:
        return str(v)
    return format(v, spec)


# ----------------------------------------------------------------------------------------------------
# RESULTS.md sections of the scene studies: each between markers, so that a study of one scene
# replaces its own section and leaves the others as they are.

def section_markers(name):
    return f"<!-- begin study:{name} -->", f"<!-- end study:{name} -->"


def extract_sections(text):
    """The marked sections of a document: {name: text between its markers}."""
    out = {}
    for m in re.finditer(r"<!-- begin study:(\S+) -->\n(.*?)<!-- end study:\1 -->", text, re.S):
        out[m.group(1)] = m.group(2)
    return out


def splice_sections(text, sections):
    """The document with each named section replaced, or appended if it has none yet."""
    for name, body in sections.items():
        b, e = section_markers(name)
        block = f"{b}\n{body.rstrip()}\n{e}"
        pat = re.compile(re.escape(b) + r".*?" + re.escape(e), re.S)
        if pat.search(text):
            text = pat.sub(lambda _m: block, text, count=1)
        else:
            text = text.rstrip() + "\n\n" + block + "\n"
    return text

