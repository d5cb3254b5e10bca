#!/usr/bin/env python3
"""Tests of the particle model in scripts/lattice_reference.py (StripModel), the independent reference
hbsph's operator options are checked against: /usr/bin/python3 tests/study/test_lattice_model.py.

References: the row-collapsed lattice model of the same file (written independently of StripModel: sums
over lattice offsets per row instead of explicit particles), closed forms (quadratic velocity fields whose
Laplacian and gradient are known), and the exact Newtonian parabola."""
import math
import os
import sys
import unittest
import warnings

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts"))
import lattice_reference as L  # noqa: E402

warnings.filterwarnings("ignore")


class PaperOperators(unittest.TestCase):
    def test_equals_row_collapsed_lattice(self):
        """The paper's operators on explicit particles give the row-collapsed model's steady state: both
        solve the same linear systems to 1e-12, so the profiles agree to 1e-9 of u_max (round-off of two
        different summation orders through ~20 Picard steps)."""
        for wall, treat, mean in (("zero", "C", "arithmetic"), ("morris", "C", "harmonic"), ("zero", "B", "arithmetic")):
            lat = L.Lattice(11, treat, mean, wall)
            u_lat, _ = lat.solve(L.HB)
            for nx in (1, 12):  # one column with its periodic images, or twelve columns
                m = L.StripModel(11, L.HB, wall=wall, wall_visc=treat, mean=mean, nx=nx)
                u = m.solve()
                rows = {}
                for y, v in zip(m.x[:m.nf, 1], u[0]):
                    rows.setdefault(round(y / m.dx), []).append(v)
                strip = np.array([np.mean(rows[j]) for j in lat.j[lat.fidx]])
                self.assertLess(np.max(np.abs(strip - u_lat)) / np.max(u_lat), 1e-9, (wall, treat, mean, nx))
                self.assertLess(np.max(np.abs(u[1])), 1e-12)  # no cross flow on the lattice

    def test_paper_reference_errors(self):
        """PHYSICS.md's 'what a correct implementation reaches': 0.43 / 0.13 at 11 / 21 rows (the lattice
        model's 0.4273 / 0.1328, to 1e-4)."""
        for ny, ref in ((11, 0.4273), (21, 0.1328)):
            m = L.StripModel(ny, L.HB)
            self.assertAlmostEqual(m.errors(m.solve())[0], ref, delta=1e-4)


class ClosedForms(unittest.TestCase):
    """u = (y (H - y), 0.3 y (H - y)): zero on both walls, Lap u = (-2, -0.6), du_x/dy = H - 2y."""

    def test_lattice_quadratic_exact(self):
        """On the lattice, the normalised and consistent operators with quadratic walls give k Lap u and the
        corrected gradient gives grad u to round-off (1e-11 relative: sums of ~30 terms of size 1/dx^2)."""
        for op in ("normalised", "consistent"):
            for ny in (11, 21, 41):
                a, near, g = L.consistency_errors(ny, 0.0, 1, op, "quadratic")
                self.assertLess(a, 1e-11, (op, ny))
                self.assertLess(g, 1e-12, (op, ny))

    def test_lattice_morris_is_not(self):
        """Control: the paper's operator misses k Lap u by the lattice second moment (1.99454/2: 2.7e-3
        inside) and Morris walls by 8% next to a wall (linear extrapolation of a parabola) at every
        resolution; walls at rest grow as 1/dx."""
        for ny in (21, 41):
            a, near, _ = L.consistency_errors(ny, 0.0, 1, "morris", "morris", "sph")
            self.assertGreater(near, 0.05)
        a21, _, _ = L.consistency_errors(21, 0.0, 1, "morris", "zero", "sph")
        a41, _, _ = L.consistency_errors(41, 0.0, 1, "morris", "zero", "sph")
        self.assertGreater(a41 / a21, 1.8)

    def test_perturbed_consistent(self):
        """Fluid particles displaced by up to 0.2 dx: the consistent operator's error stays bounded (it is
        exact for quadratics given an exact gradient; what remains is the corrected gradient's first-order
        error on disorder: measured 2.6e-2 .. 3.7e-2 at 21-81 rows, bound 0.06), while the Morris and
        normalised forms grow as 1/dx (measured 2.3 -> 10 from 21 to 81 rows; bound: above 1 and growing)."""
        for ny in (21, 41):
            a, near, g = L.consistency_errors(ny, 0.2, 1, "consistent", "quadratic")
            self.assertLess(a, 0.06, ny)
        m21 = L.consistency_errors(21, 0.2, 1, "normalised", "quadratic")[0]
        m41 = L.consistency_errors(41, 0.2, 1, "normalised", "quadratic")[0]
        self.assertGreater(m21, 1.0)
        self.assertGreater(m41, 1.5 * m21)

    def test_perturbed_gradient_first_order(self):
        """The corrected gradient of a quadratic on the perturbed lattice converges at first order (an
        exact linear reproduction; measured 1.2e-2, 6.2e-3 at 21, 41 rows: ratio 1.9, bound > 1.6)."""
        g21 = L.consistency_errors(21, 0.2, 1, "consistent", "quadratic")[2]
        g41 = L.consistency_errors(41, 0.2, 1, "consistent", "quadratic")[2]
        self.assertGreater(g21 / g41, 1.6)


class AccurateOperators(unittest.TestCase):
    def test_newtonian_parabola_exact(self):
        """Newtonian channel with the accurate operators on the lattice: the steady state is the exact
        parabola (the operator and the walls are exact for quadratics), to 1e-12."""
        for ny in (11, 21, 41):
            m = L.StripModel(ny, L.NEWT, **L.ACCURATE)
            self.assertLess(m.errors(m.solve())[0], 1e-12)

    def test_hb_targets(self):
        """The HB benchmark with the accurate operators: issue 14's targets 3% at 21 rows (measured 0.80%)
        and a second-order-like fall from 11 to 41 rows (measured 1.90%, 0.80%, 0.25%: each step at least 2x)."""
        e = []
        for ny in (11, 21, 41):
            m = L.StripModel(ny, L.HB, **L.ACCURATE)
            e.append(m.errors(m.solve())[0])
            self.assertTrue(m.info["converged"])
        self.assertLess(e[1], 0.03)
        self.assertGreater(e[0] / e[1], 2.0)
        self.assertGreater(e[1] / e[2], 2.0)

    def test_pair_shear_rate_simple_shear(self):
        """Couette flow (upper wall moving at U): u = U y/H is linear, so every operator option must give
        it exactly; the pair shear rate equals U/H on every pair (1e-12)."""
        U = 0.7
        for o in (L.ACCURATE, dict(L.ACCURATE, operator="consistent"), dict(L.ACCURATE, wall="morris")):
            m = L.StripModel(21, L.NEWT, u_wall=(U, 0.0), **o)
            y = m.x[:m.nf, 1]
            u = np.stack([U * y / L.H, 0 * y])
            self.assertLess(np.max(np.abs(m.accel(u))), 1e-9 * U / L.H ** 2, o)
            mm = L.StripModel(21, L.HB, u_wall=(U, 0.0), **o)
            _, mq, gd, _ = mm.viscosities(u)
            gq = mm.gd_of(mm.pair_grad(u, mm.grad(u)))[mm.ifl]
            self.assertLess(np.max(np.abs(gq - U / L.H)), 1e-12 * U / L.H, o)


if __name__ == "__main__":
    unittest.main()
