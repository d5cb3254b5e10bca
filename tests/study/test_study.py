#!/usr/bin/env python3
"""Tests of the study code's parsing and fitting (scripts/study_lib.py, scripts/study.py), on files and
numbers made here: /usr/bin/python3 tests/study/test_study.py (plain unittest, no hbsph run)."""
import json
import math
import os
import shutil
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts"))
import study_lib as L  # noqa: E402
import study  # noqa: E402

SUMMARY = {"scene": "poiseuille", "dim": 2, "ranks": 2, "ny": 11, "n_fluid": 108, "n_total": 180, "dx": 0.05,
           "h": 0.075, "c0": 10.66666667, "rheology": "herschel_bulkley", "hb_k": 0.5, "hb_n": 0.5, "hb_tau0": 0.5,
           "hb_gamma0": 0.001, "viscous_scheme": "implicit", "snes_type": "newtonls", "theta": 1, "steps": 1200,
           "t_final": 2.011299198, "dt_last": 0.001669749026, "wall_seconds": 10.77944422,
           "particle_steps_per_second": 20038.13885, "err_l2_rel": 0.4642776803, "err_linf_rel": None,
           "snes_iterations": 2254, "ksp_iterations": 11478, "solves": 1200, "snes_per_step": 1.878333333,
           "ksp_per_step": 9.565, "rebuilds": 134, "repartitions": 1, "steady": True, "status": "ok",
           "stop_reason": "steady"}

PROFILE = """x,y,ux,uy,rho,p,gammadot,mu_eff,ux_exact
0.05,0.05,0.3,-7.7e-05,0.99998,-0.0014,4.375,0.353,0.6166
0.10,0.25,1.0,0,1.0,0,1e-05,516.0,1.0666
0.15,0.45,0.3,7.7e-05,0.99998,-0.0014,4.375,0.353,0.6166
"""

HISTORY = """wall_seconds,t,err_l2_rel
0.0568667,0,1
2.07617,0.3371718601,0.5262193862
4.08916,0.6101552966,0.4775231273
"""

PROGRESS = """hbsph: scene poiseuille, 2D, 108 fluid + 72 wall particles, dx 0.05, h 0.075, c0 10.6667
step       0  t 0.00000e+00  dt 0.000e+00  wall     0.06 s  steps/s      0.0  err_l2 1.0000e+00  rate 0.00e+00
step 0: viscous solve failed; retry 1 of 3 with dt = 0.000878906
step     198  t 3.37172e-01  dt 1.680e-03  wall     2.08 s  steps/s     98.1  err_l2 5.2622e-01  rate 0.00e+00  snes/step 1.44 ksp/step 7.3
step     361  t 6.10155e-01  dt 1.672e-03  wall     4.09 s  steps/s     81.0  err_l2 n/a  rate 2.94e+00
"""

# An excerpt of a real -log_view report (PETSc 3.18), two stages.
LOG_VIEW = """------------------------------------------------------------------ PETSc Performance Summary: ------------------------------------------------------------------

build-study/hbsph on a  named vm with 2 processors, by Unknown Sun Dec 13 02:04:57 2026
Using Petsc Release Version 3.18.5, Feb 27, 2023

                         Max       Max/Min     Avg       Total
Time (sec):           4.636e+00     1.000   4.636e+00
Objects:              5.244e+03     1.012   5.214e+03

Summary of Stages:   ----- Time ------  ----- Flop ------  --- Messages ---  -- Message Lengths --  -- Reductions --
                        Avg     %Total     Avg     %Total    Count   %Total     Avg         %Total    Count   %Total
 0:      Main Stage: 4.6773e-01  10.1%  0.0000e+00   0.0%  1.000e+01   0.0%  8.960e+02        0.0%  6.600e+01   0.7%
 1:           Setup: 3.8820e-03   0.1%  0.0000e+00   0.0%  3.400e+01   0.1%  6.687e+02        0.1%  1.400e+01   0.1%
 2:        TimeLoop: 4.1476e+00  89.5%  1.2558e+08 100.0%  3.406e+04  99.9%  6.068e+02       99.8%  9.572e+03  98.9%

------------------------------------------------------------------------------------------------------------------------
Event                Count      Time (sec)     Flop                              --- Global ---  --- Stage ----  Total
                   Max Ratio  Max     Ratio   Max  Ratio  Mess   AvgLen  Reduct  %T %F %M %L %R  %T %F %M %L %R Mflop/s
------------------------------------------------------------------------------------------------------------------------

--- Event Stage 0: Main Stage

HaloUpdate            10 1.0 5.9551e-05 1.2 0.00e+00 0.0 1.0e+01 9.0e+02 0.0e+00  0  0  0  0  0   0  0 100 100  0     0
Output                 3 1.0 4.5248e-01 1.0 0.00e+00 0.0 0.0e+00 0.0e+00 5.1e+01 10  0  0  0  1  97  0  0  0 77     0

--- Event Stage 2: TimeLoop

HaloUpdate         13460 1.0 7.4774e-01 1.1 0.00e+00 0.0 1.3e+04 8.4e+02 0.0e+00 16  0 40 54  0  17  0 40 55  0     0
NeighbourSearch      213 1.0 2.0327e-02 1.5 0.00e+00 0.0 0.0e+00 0.0e+00 0.0e+00  0  0  0  0  0   0  0  0  0  0     0
ViscSolve            200 1.0 3.9945e+00 1.0 7.08e+07 1.3 3.1e+04 5.8e+02 8.9e+03 86 100 90 86 92  96 100 90 86 93    31
Report                 2 1.0 2.2298e-02 681.4 0.00e+00 0.0 0.0e+00 0.0e+00 6.0e+00  0  0  0  0  0   0  0  0  0  0     0
------------------------------------------------------------------------------------------------------------------------

Object Type          Creations   Destructions. Reports information only for process 0.

--- Event Stage 0: Main Stage

   Star Forest Graph     0              1
"""


class Parsing(unittest.TestCase):
    def setUp(self):
        self.d = tempfile.mkdtemp(prefix="hbsph_study_test_")

    def tearDown(self):
        shutil.rmtree(self.d, ignore_errors=True)

    def write(self, name, text):
        with open(os.path.join(self.d, name), "w") as f:
            f.write(text)

    def test_summary(self):
        self.write("summary.json", json.dumps(SUMMARY))
        s = L.read_summary(self.d)
        self.assertEqual(s["steps"], 1200)
        self.assertIsNone(s["err_linf_rel"])
        self.assertIs(s["steady"], True)
        self.assertEqual(L.read_summary(os.path.join(self.d, "summary.json"))["status"], "ok")

    def test_summary_missing_or_truncated(self):
        self.assertIsNone(L.read_summary(self.d))
        self.write("summary.json", '{"scene": "poiseuille", "st')
        self.assertIsNone(L.read_summary(self.d))

    def test_profile(self):
        self.write("profile.csv", PROFILE)
        p = L.read_profile(self.d)
        self.assertEqual(len(p["x"]), 3)
        self.assertEqual(sorted(p), sorted("x,y,ux,uy,rho,p,gammadot,mu_eff,ux_exact".split(",")))
        self.assertAlmostEqual(p["ux_exact"][1], 1.0666)
        self.assertAlmostEqual(p["uy"][0], -7.7e-05)
        self.assertEqual(list(L.yielded_mask(p["gammadot"], 1e-3)), [True, False, True])

    def test_profile_nan_and_bad_rows(self):
        self.write("p.csv", "a,b\n1,nan\n\n2,\n")
        c = L.read_csv_columns(os.path.join(self.d, "p.csv"))
        self.assertEqual(c["a"], [1.0, 2.0])
        self.assertTrue(math.isnan(c["b"][0]) and math.isnan(c["b"][1]))
        self.write("q.csv", "a,b\n1,2,3\n")
        with self.assertRaises(ValueError):
            L.read_csv_columns(os.path.join(self.d, "q.csv"))

    def test_error_history(self):
        self.write("error_history.csv", HISTORY)
        w, t, e = L.read_error_history(self.d)
        self.assertEqual(len(w), 3)
        self.assertAlmostEqual(w[1], 2.07617)
        self.assertAlmostEqual(t[2], 0.6101552966)
        self.assertAlmostEqual(e[0], 1.0)

    def test_progress_lines(self):
        p = L.parse_progress(PROGRESS)
        self.assertEqual([q["step"] for q in p], [0, 198, 361])
        self.assertAlmostEqual(p[1]["t"], 0.337172)
        self.assertAlmostEqual(p[1]["dt"], 1.68e-3)
        self.assertAlmostEqual(p[1]["wall"], 2.08)
        self.assertAlmostEqual(p[1]["err_l2"], 0.52622)
        self.assertAlmostEqual(p[1]["snes_per_step"], 1.44)
        self.assertAlmostEqual(p[1]["ksp_per_step"], 7.3)
        self.assertIsNone(p[0]["snes_per_step"])
        self.assertIsNone(p[2]["err_l2"])  # n/a: no exact solution

    def test_log_view(self):
        log = L.parse_log_view(LOG_VIEW)
        self.assertAlmostEqual(log["total_time"], 4.636)
        self.assertAlmostEqual(log["stages"]["TimeLoop"], 4.1476)
        self.assertAlmostEqual(log["stages"]["Main Stage"], 0.46773)
        tl = log["events"]["TimeLoop"]
        self.assertEqual(tl["HaloUpdate"]["count"], 13460)
        self.assertAlmostEqual(tl["ViscSolve"]["time"], 3.9945)
        self.assertEqual(tl["ViscSolve"]["pct_stage"], 96)
        self.assertAlmostEqual(tl["Report"]["time_ratio"], 681.4)
        self.assertNotIn("Star", log["events"]["Main Stage"])  # the object table is not an event table
        tt = L.event_times(log, ["HaloUpdate", "ViscMatrix"])
        self.assertAlmostEqual(tt["HaloUpdate"], 7.4774e-01 + 5.9551e-05)
        self.assertEqual(tt["ViscMatrix"], 0.0)
        self.assertAlmostEqual(L.event_times(log, ["HaloUpdate"], stages=["TimeLoop"])["HaloUpdate"], 0.74774)

    def test_record_of_a_finished_and_of_a_stopped_run(self):
        self.write("summary.json", json.dumps(SUMMARY))
        self.write("profile.csv", PROFILE)
        self.write("error_history.csv", HISTORY)
        r = study.make_record("x", self.d, ["hbsph"], ["-ny", "11"], 0, False, None, 11.0, PROGRESS)
        self.assertEqual(r["status"], "ok")
        self.assertEqual(r["history"]["err"][2], 0.4775231273)  # from error_history.csv, not stdout
        self.assertAlmostEqual(r["umax"], 1.0)
        self.assertEqual(r["steps"], 1200)
        empty = tempfile.mkdtemp(dir=self.d)
        r = study.make_record("y", empty, ["hbsph"], [], -15, True, 4.0, 5.0, PROGRESS)
        self.assertEqual(r["status"], "time limit")
        self.assertEqual(r["steps"], 361)
        self.assertAlmostEqual(r["dt_last"], 1.672e-3)
        self.assertEqual(r["history"]["wall"], [0.06, 2.08, 4.09])
        r = study.make_record("z", empty, ["hbsph"], [], 1, False, None, 1.0, "[0]PETSC ERROR: x\nhbsph: -ny 3 is too small\n")
        self.assertEqual(r["status"], "error")
        self.assertIn("-ny 3 is too small", r["stop_reason"])
        self.write("summary.json", json.dumps(dict(SUMMARY, status="failed", stop_reason="diverged: x")))
        r = study.make_record("w", self.d, ["hbsph"], [], 1, False, None, 1.0, "")
        self.assertEqual((r["status"], r["stop_reason"]), ("failed", "diverged: x"))

    def test_options_file(self):
        self.write("a.opts", "# comment\n-ny 21\n-hb_gamma0 1e-3  # trailing\n-flag\n")
        o = study.read_options_file(os.path.join(self.d, "a.opts"))
        self.assertEqual(o, {"ny": "21", "hb_gamma0": "1e-3", "flag": "true"})


class Classes(unittest.TestCase):
    def test_stiff_class(self):
        # a run hbsph stopped is a failure even when its error had grown past the unstable threshold
        self.assertEqual(study.stiff_class("failed", 3.39), "failed")
        self.assertEqual(study.stiff_class("failed", None), "failed")
        self.assertEqual(study.stiff_class("error", 0.1), "failed")
        # a run that kept going with an error worse than the fluid at rest is unstable, not stable
        self.assertEqual(study.stiff_class("time limit", 763.0), "unstable")
        self.assertEqual(study.stiff_class("ok", study.UNSTABLE_ERR * 1.01), "unstable")
        self.assertEqual(study.stiff_class("ok", 0.43), "ok")
        self.assertEqual(study.stiff_class("time limit", 0.9), "time limit")
        self.assertEqual(study.stiff_class("ok", None), "ok")  # no-flow cases have no relative error

    def test_variants(self):
        v = study.parse_variants(["morris+harmonic=-wall_velocity morris -visc_mean harmonic", "plain="])
        self.assertEqual(v, [("morris+harmonic", ["-wall_velocity", "morris", "-visc_mean", "harmonic"]), ("plain", [])])
        with self.assertRaises(SystemExit):
            study.parse_variants(["no-equals-sign"])


class Fitting(unittest.TestCase):
    def test_order_exact(self):
        dx = [0.05, 0.025, 0.0125, 0.00625]
        for p in (1.0, 1.6, 2.0):
            err = [3.7 * h ** p for h in dx]
            q, c = L.fit_order(dx, err)
            self.assertAlmostEqual(q, p, delta=1e-12)
            self.assertAlmostEqual(c, 3.7, delta=1e-9)
            for r in L.pairwise_orders(dx, err):
                self.assertAlmostEqual(r, p, delta=1e-12)

    def test_order_least_squares(self):
        # log e = 2 log dx +- 0.1 alternating: the least-squares slope of a known set
        dx = [0.4, 0.2, 0.1, 0.05]
        err = [h ** 2 * math.exp(0.1 * (-1) ** i) for i, h in enumerate(dx)]
        x = [math.log(h) for h in dx]
        y = [math.log(e) for e in err]
        mx, my = sum(x) / 4, sum(y) / 4
        slope = sum((a - mx) * (b - my) for a, b in zip(x, y)) / sum((a - mx) ** 2 for a in x)
        self.assertAlmostEqual(L.fit_order(dx, err)[0], slope, delta=1e-12)
        self.assertEqual(L.fit_order([0.1], [0.01]), (None, None))
        self.assertEqual(L.fit_order([0.1, 0.05], [0.01, None]), (None, None))
        self.assertEqual(L.pairwise_orders([0.1, 0.05, 0.025], [0.01, 0.0, 0.001]), [None, None])

    def test_time_to_error(self):
        wall = [0.0, 1.0, 2.0, 4.0]
        err = [1.0, 0.5, 0.25, 0.125]
        self.assertEqual(L.time_to_error(wall, err, 0.5), 1.0)
        self.assertAlmostEqual(L.time_to_error(wall, err, math.sqrt(0.5 * 0.25)), 1.5, delta=1e-12)  # log-linear
        self.assertAlmostEqual(L.time_to_error(wall, err, 0.125 * math.sqrt(2)), 3.0, delta=1e-12)
        self.assertEqual(L.time_to_error(wall, err, 2.0), 0.0)
        self.assertIsNone(L.time_to_error(wall, err, 0.1))
        # non-monotone history: the first crossing counts; non-finite points are skipped
        self.assertAlmostEqual(L.time_to_error([0, 1, 2, 3], [1.0, float("nan"), 0.25, 0.5], 0.5), 1.0, delta=1e-12)
        self.assertEqual(L.time_to_error([0, 1, 2], [0.9, 0.3, 0.6], 0.3), 1.0)
        self.assertIsNone(L.time_to_error([], [], 0.5))

    def test_wall_rate(self):
        t = [0.0, 0.1, 0.2, 0.3, 0.4]
        w = [5.0, 7.0, 9.0, 11.0, 13.0]
        self.assertAlmostEqual(L.wall_rate(w, t), 20.0, delta=1e-12)
        self.assertIsNone(L.wall_rate([1.0], [0.0]))

    def test_interp(self):
        self.assertAlmostEqual(L.interp_monotone([0, 1, 2], [0, 10, 30], 1.5), 20.0)
        self.assertEqual(L.interp_monotone([0, 1], [3, 4], -1), 3)
        self.assertEqual(L.interp_monotone([0, 1], [3, 4], 7), 4)
        self.assertIsNone(L.interp_monotone([], [], 1))

    def test_exact_profile(self):
        import numpy as np
        H, G, k, n, tau0 = 0.5, 10.0, 0.5, 0.5, 0.5
        self.assertAlmostEqual(L.poiseuille_umax(H, G, k, n, tau0), 16.0 / 15.0, delta=1e-12)
        y = np.linspace(0, H, 101)
        u = L.poiseuille_exact(y, H, G, k, n, tau0)
        self.assertAlmostEqual(u[0], 0.0, delta=1e-14)
        self.assertAlmostEqual(u[-1], 0.0, delta=1e-14)
        self.assertAlmostEqual(float(np.max(u)), 16.0 / 15.0, delta=1e-12)
        plug = np.abs(y - H / 2) < tau0 / G
        self.assertTrue(np.allclose(u[plug], 16.0 / 15.0))
        # Newtonian: G/(2 mu) y (H - y)
        un = L.poiseuille_exact(y, H, G, *L.exact_params("newtonian", k, n, tau0))
        self.assertTrue(np.allclose(un, G / (2 * k) * y * (H - y), rtol=1e-12, atol=1e-14))
        # no flow past tau0 = G H / 2
        self.assertEqual(L.poiseuille_umax(H, G, k, n, G * H / 2), 0.0)
        self.assertEqual(float(np.max(np.abs(L.poiseuille_exact(y, H, G, k, n, 3.0)))), 0.0)
        self.assertEqual(L.exact_params("bingham", k, n, tau0), (k, 1.0, tau0))
        self.assertEqual(L.exact_params("power_law", k, n, tau0), (k, n, 0.0))

    def test_relative_errors(self):
        l2, linf = L.relative_errors([1.1, 2.0], [1.0, 2.0])
        self.assertAlmostEqual(l2, 0.1 / math.sqrt(5), delta=1e-14)
        self.assertAlmostEqual(linf, 0.05, delta=1e-14)
        self.assertEqual(L.relative_errors([0.1], [0.0]), (None, None))

    def test_unyielded_band(self):
        H = 0.5
        ys = [0.05 * j for j in range(1, 10)]
        y = [v for v in ys for _ in range(3)]
        gd = [(1e-5 if abs(v - 0.25) < 0.06 else 1.0) for v in y]
        lo, hi = L.unyielded_band(y, gd, 1e-3, H)
        self.assertAlmostEqual(lo, 0.2, delta=1e-12)
        self.assertAlmostEqual(hi, 0.3, delta=1e-12)
        self.assertIsNone(L.unyielded_band(y, [1.0] * len(y), 1e-3, H))
        # particles a little off their rows: grouped by y / dx
        yj = [v + 1e-4 * ((i % 3) - 1) for i, v in enumerate(y)]
        lo, hi = L.unyielded_band(yj, gd, 1e-3, H, dx=0.05)
        self.assertAlmostEqual(lo, 0.2, delta=1e-12)
        self.assertAlmostEqual(hi, 0.3, delta=1e-12)
        ys2, m = L.row_means(yj, gd, dx=0.05)
        self.assertEqual(len(ys2), 9)
        self.assertAlmostEqual(m[4], 1e-5)

    def test_explicit_ratio_measured_and_extrapolated(self):
        """Explicit: err = exp(-t), 100 wall s per simulated s, run to t = 1; implicit: 1 wall s per
        simulated s, run to t = 3. At err exp(-1) the ratio is measured (100); at exp(-2) it is
        extrapolated (explicit rate x t = 2 -> 200 s against 2 s)."""
        import types
        ts = [0.01 * i for i in range(101)]
        tsi = [0.01 * i for i in range(301)]

        def rec(t, wall_per_t):
            return {"history": {"wall": [wall_per_t * v for v in t], "t": t, "err": [math.exp(-v) for v in t]},
                    "dt_last": 1e-6, "t": t[-1]}
        recs = [("explicit", None, rec(ts, 100.0)), ("newton", 1.0, rec(tsi, 1.0))]
        a = types.SimpleNamespace(target_factors=[1.0])
        out = study.explicit_ratios(a, 11, recs, math.exp(-2.0))
        meas = [r for r in out if r["kind"] == "measured"]
        extra = [r for r in out if r["kind"].startswith("EXTRAPOLATED")]
        self.assertEqual(len(meas), 1)
        self.assertAlmostEqual(meas[0]["target"], math.exp(-1.0), delta=1e-12)
        self.assertAlmostEqual(meas[0]["ratio"], 100.0, delta=1e-6)
        self.assertEqual(len(extra), 1)
        self.assertAlmostEqual(extra[0]["explicit_wall"], 200.0, delta=1e-6)
        self.assertAlmostEqual(extra[0]["ratio"], 100.0, delta=1e-6)

    def test_core_limits(self):
        txt = "noise\ncore flops_per_s 1.5e+10 flop/s (x)\ncore gathers_per_s 8e8 1/s\n"
        self.assertEqual(L.parse_core_limits(txt), {"flops_per_s": 1.5e10, "gathers_per_s": 8e8})

    def test_phase_throughput(self):
        # 1000 particles, 10 steps, 2 ranks; Continuity takes 0.5 s for 10 calls over 20000 fluid pairs:
        # particle-steps/s/core = 1000 * 10 / (0.5 * 2) = 1e4, pairs/s/core = 20000 * 10 / (0.5 * 2) = 2e5,
        # and with the 2D cost of continuity (8 d + 7 = 23 flop, 6 gathers) against 1e7 flop/s and 1e6
        # gathers/s: shares 2e5 * 23 / 1e7 = 0.46 and 2e5 * 6 / 1e6 = 1.2.
        s = {"steps": 10, "ranks": 2, "n_total": 1000, "dim": 2, "neighbour_pairs": 25000, "fluid_neighbour_pairs": 20000,
             "viscous_scheme": "explicit", "particle_steps_per_second": 5000.0, "wall_seconds": 2.0, "cpu_seconds": 4.0}
        ev = {"Continuity": {"count": 10, "time": 0.5}, "PressureForce": {"count": 10, "time": 0.25},
              "NeighbourSearch": {"count": 12, "time": 1.0}}
        log = {"events": {"TimeLoop": ev, "Setup": {"Continuity": {"count": 1, "time": 9.0}}}}
        rows = {r["phase"]: r for r in L.phase_throughput(s, log, {"flops_per_s": 1e7, "gathers_per_s": 1e6})}
        c = rows["continuity"]
        self.assertAlmostEqual(c["particle_steps_per_s_per_core"], 1e4, delta=1e-9)
        self.assertAlmostEqual(c["pairs_per_s_per_core"], 2e5, delta=1e-6)
        self.assertAlmostEqual(c["flop_share"], 0.46, delta=1e-12)
        self.assertAlmostEqual(c["gather_share"], 1.2, delta=1e-12)
        # the kernel update runs over all 25000 pairs once per step
        self.assertAlmostEqual(rows["neighbour_search"]["pairs_per_s_per_core"], 25000 * 10 / 2.0, delta=1e-6)
        # explicit terms: continuity + pressure = 0.75 s; the whole step: 5000 / 2 ranks
        self.assertAlmostEqual(rows["explicit_terms"]["particle_steps_per_s_per_core"], 1000 * 10 / (0.75 * 2), delta=1e-9)
        self.assertAlmostEqual(rows["explicit_step"]["particle_steps_per_s_per_core"], 2500.0, delta=1e-12)
        # by the CPU time of the busiest rank: 1000 * 10 / (4 s * 2 ranks)
        self.assertAlmostEqual(rows["explicit_step_cpu"]["particle_steps_per_s_per_core"], 1250.0, delta=1e-12)


if __name__ == "__main__":
    unittest.main(verbosity=1)
