/* Unit tests of the exact Herschel-Bulkley Poiseuille profile, include/hbsph/exact.h, against PHYSICS.md
   "The benchmark": y0 = tau0/G, s = |y - H/2|, c = n/(n+1) (G/k)^(1/n), e = (n+1)/n,
     u = c [ (H/2 - y0)^e - (s - y0)^e ] for s >= y0, flat c (H/2 - y0)^e for s < y0, 0 if y0 >= H/2. */
#include "hbsph_check.h"
#include <hbsph/exact.h>

/* The benchmark: H = 0.5 m, G = 10 Pa/m, k = 0.5 Pa s^n, n = 0.5, tau0 = 0.5 Pa (y0 = 0.05 m). */
#define BH 0.5
#define BG 10.0
#define BK 0.5
#define BN 0.5
#define BT 0.5

static double u_bench(double y)
{
  return HbsphPoiseuilleExact(y, BH, BG, BK, BN, BT);
}

static void test_walls(void **state)
{
  (void)state;
  /* no slip: exactly 0 at y = 0 and y = H (and outside the channel) */
  assert_true(u_bench(0.0) == 0.0);
  assert_true(u_bench(BH) == 0.0);
  assert_true(u_bench(-0.1) == 0.0);
  assert_true(u_bench(BH + 0.1) == 0.0);
  /* and continuous there: next to the wall u ~ 16 y (wall shear rate 16 1/s), so u(1e-9) ~ 1.6e-8.
     Relative 1e-6: the next term of the expansion is (1/2) u'' y^2 with u'' = -c e (e-1) (s-y0)^(e-2) =
     -160, i.e. 8e-17 against 1.6e-8, but u itself is a difference top - (s - y0)^e of two numbers
     ~8e-3, so it loses ~1e-18/1.6e-8 ~ 1e-10 to cancellation. */
  CHECK_REL(u_bench(1e-9), 16.0 * 1e-9, 1e-6);
  CHECK_REL(u_bench(BH - 1e-9), 16.0 * 1e-9, 1e-6);
}

static void test_plug(void **state)
{
  (void)state;
  /* Inside the plug |y - H/2| < y0 = 0.05 the velocity is the same constant everywhere (exact: the same
     expression c top is returned), equal to u_max = 16/15 m/s: c = (1/3) 20^2 = 400/3, top = 0.2^3 =
     0.008, c top = 3.2/3 = 16/15. 1e-14 relative (pow of exact-ish binary numbers). */
  const double umax = u_bench(0.5 * BH);
  CHECK_REL(umax, 16.0 / 15.0, 1e-14);
  const double offs[] = {0.0, 1e-6, 0.01, 0.025, 0.049, 0.05 * (1.0 - 1e-12)};
  for (size_t i = 0; i < sizeof offs / sizeof offs[0]; i++) {
    assert_true(u_bench(0.25 + offs[i]) == umax);
    assert_true(u_bench(0.25 - offs[i]) == umax);
  }
  /* outside the plug u is strictly smaller, by c (s - y0)^3 = (400/3) 1e-6 at s - y0 = 0.01 */
  CHECK_REL(umax - u_bench(0.25 + 0.06), 400.0 / 3.0 * 1e-6, 1e-9);
  assert_true(u_bench(0.25 + 0.05 + 1e-4) < umax);
}

static void test_symmetry(void **state)
{
  (void)state;
  /* u(H/2 + d) = u(H/2 - d): s = |y - H/2| is the same up to the rounding of H/2 +- d, which moves u by
     |u'| ulp(y) ~ 16 x 6e-17; absolute 1e-14. A second, asymmetric parameter set too. */
  for (int i = 1; i < 250; i++) {
    const double d = i * 1e-3;
    CHECK_ABS(u_bench(0.25 + d), u_bench(0.25 - d), 1e-14);
    CHECK_ABS(HbsphPoiseuilleExact(0.3 + d * 1.2, 0.6, 8.0, 0.4, 0.7, 0.3), HbsphPoiseuilleExact(0.3 - d * 1.2, 0.6, 8.0, 0.4, 0.7, 0.3), 1e-13);
  }
}

/* Flow rate per unit width: composite Simpson on N (even) intervals of [0, H]. */
static double simpson_Q(double H, double G, double k, double n, double tau0, int N)
{
  const double hs = H / N;
  double s        = 0.0;
  for (int i = 0; i <= N; i++) s += (i == 0 || i == N ? 1.0 : (i % 2 ? 4.0 : 2.0)) * HbsphPoiseuilleExact(i * hs, H, G, k, n, tau0);
  return s * hs / 3.0;
}

/* Q = 2 [ c top y0 + int_{y0}^{H/2} c (top - (s - y0)^e) ds ]
     = 2 c [ top y0 + top (H/2 - y0) - (H/2 - y0)^(e+1) / (e+1) ],  top = (H/2 - y0)^e. */
static double closed_Q(double H, double G, double k, double n, double tau0)
{
  const double y0 = tau0 / G, e = (n + 1.0) / n, c = n / (n + 1.0) * pow(G / k, 1.0 / n), L = 0.5 * H - y0, top = pow(L, e);
  return 2.0 * c * (top * y0 + top * L - pow(L, e + 1.0) / (e + 1.0));
}

static void test_flow_rate(void **state)
{
  (void)state;
  /* Simpson with N = 4000 intervals. For the benchmark (e = 3) u is a cubic on each side of the plug and
     the plug edges 0.2, 0.3 fall on panel boundaries, so Simpson is exact up to round-off (measured
     3e-15 .. 5e-14 for N = 1000 .. 16000). For n = 0.7 (e = 17/7, non-integer) the kink at the plug edge
     (u - u_max ~ (s - y0)^2.43) does not fall on a node and limits Simpson to ~h^3.4: measured 3.9e-11
     at N = 1000 and 1.4e-13 at N = 4000. Tolerance 1e-11 relative, round-off of N terms included.
     The benchmark value is also checked by hand: Q = 2 (400/3) [0.008 (0.05) + 0.008 (0.2) - 0.2^4/4]
     = 2 (400/3)(0.0016) = 0.42666... = 32/75. */
  CHECK_REL(closed_Q(BH, BG, BK, BN, BT), 32.0 / 75.0, 1e-14);
  CHECK_REL(simpson_Q(BH, BG, BK, BN, BT, 4000), closed_Q(BH, BG, BK, BN, BT), 1e-11);
  CHECK_REL(simpson_Q(0.6, 8.0, 0.4, 0.7, 0.3, 4000), closed_Q(0.6, 8.0, 0.4, 0.7, 0.3), 1e-11);
  /* shear thickening n = 1.5 (e = 5/3) and Newtonian (Q = G H^3 / (12 k)) */
  CHECK_REL(simpson_Q(0.4, 5.0, 1.3, 1.5, 0.2, 4000), closed_Q(0.4, 5.0, 1.3, 1.5, 0.2), 1e-10);
  CHECK_REL(simpson_Q(0.5, 10.0, 0.5, 1.0, 0.0, 4000), 10.0 * 0.125 / (12.0 * 0.5), 1e-13);
}

static void test_newtonian_limit(void **state)
{
  (void)state;
  /* n = 1, tau0 = 0: u = G/(2k) y (H - y). 1e-13 relative (the header forms (H/2)^2 - (y - H/2)^2, which
     cancels near the walls: at y = 1e-3 H it loses ~3 digits, still ~1e-13). */
  const double H = 0.5, G = 10.0, k = 0.5;
  for (int i = 1; i < 1000; i++) {
    const double y = i * H / 1000.0;
    CHECK_REL(HbsphPoiseuilleExact(y, H, G, k, 1.0, 0.0), G / (2.0 * k) * y * (H - y), 1e-13);
  }
}

static void test_no_flow(void **state)
{
  (void)state;
  /* y0 = tau0/G >= H/2: the yield stress exceeds the wall stress G H/2, nothing moves (exact zeros).
     tau0 = G H / 2 = 2.5 is the threshold. */
  const double taus[] = {2.5, 2.5000001, 3.0, 100.0};
  for (size_t t = 0; t < sizeof taus / sizeof taus[0]; t++)
    for (int i = 0; i <= 100; i++) assert_true(HbsphPoiseuilleExact(i * BH / 100.0, BH, BG, BK, BN, taus[t]) == 0.0);
  /* just below the threshold there is a thin sheared layer and a slow plug: u_max = c L^3 with
     L = H/2 - y0 = 1e-3: (400/3) 1e-9, relative 1e-9 (L itself is a difference losing ~3 digits) */
  CHECK_REL(HbsphPoiseuilleExact(0.25, BH, BG, BK, BN, 2.49), 400.0 / 3.0 * 1e-9, 1e-9);
}

static void test_wall_shear_rate(void **state)
{
  (void)state;
  /* |du/dy| at the walls = (G/k)^(1/n) (H/2 - y0)^(1/n) = 400 x 0.04 = 16 1/s for the benchmark
     (PHYSICS.md). One-sided second-order difference (-3 u0 + 4 u1 - u2)/(2 d), d = 1e-6: truncation
     d^2/3 |u'''| = 1e-12/3 x 800 ~ 3e-10; round-off ~1e-16 / 1e-6 = 1e-10. Tolerance 1e-7 absolute. */
  const double d  = 1e-6;
  const double g0 = (-3.0 * u_bench(0.0) + 4.0 * u_bench(d) - u_bench(2.0 * d)) / (2.0 * d);
  const double gH = (3.0 * u_bench(BH) - 4.0 * u_bench(BH - d) + u_bench(BH - 2.0 * d)) / (2.0 * d);
  CHECK_ABS(g0, 16.0, 1e-7);
  CHECK_ABS(gH, -16.0, 1e-7);
  /* Newtonian: G H / (2 k) = 5 1/s */
  const double gn = (-3.0 * HbsphPoiseuilleExact(0.0, BH, BG, BK, 1.0, 0.0) + 4.0 * HbsphPoiseuilleExact(d, BH, BG, BK, 1.0, 0.0) - HbsphPoiseuilleExact(2.0 * d, BH, BG, BK, 1.0, 0.0)) / (2.0 * d);
  CHECK_ABS(gn, 5.0, 1e-7);
}

static void test_momentum_balance(void **state)
{
  (void)state;
  /* The profile must solve the steady momentum balance it comes from: the shear stress is linear,
     tau(s) = G s, and in the yielded region tau = k |du/dy|^n + tau0. Checked at several s in (y0, H/2)
     with a central difference (step 1e-6: truncation 1e-12 |u'''|/6 over |u'| ~ 1e-10 relative,
     round-off 1e-16/1e-6 / |u'| ~ 1e-10/|u'|; tolerance 1e-7 relative on the stress) for the benchmark and
     for n = 0.7 and n = 1.5. This catches a dropped k or a misplaced bracket (the paper's eq. 23). */
  const double sets[][5] = {{BH, BG, BK, BN, BT}, {0.6, 8.0, 0.4, 0.7, 0.3}, {0.4, 5.0, 1.3, 1.5, 0.2}};
  for (int p = 0; p < 3; p++) {
    const double H = sets[p][0], G = sets[p][1], k = sets[p][2], n = sets[p][3], tau0 = sets[p][4], y0 = tau0 / G;
    for (int i = 1; i < 10; i++) {
      const double s = y0 + (0.5 * H - y0) * i / 10.0, y = 0.5 * H - s, d = 1e-6;
      const double du = (HbsphPoiseuilleExact(y + d, H, G, k, n, tau0) - HbsphPoiseuilleExact(y - d, H, G, k, n, tau0)) / (2.0 * d);
      assert_true(du > 0.0); /* lower half: u grows towards the centre */
      CHECK_REL(k * pow(fabs(du), n) + tau0, G * s, 1e-7);
    }
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_walls),           cmocka_unit_test(test_plug),    cmocka_unit_test(test_symmetry),        cmocka_unit_test(test_flow_rate),
      cmocka_unit_test(test_newtonian_limit), cmocka_unit_test(test_no_flow), cmocka_unit_test(test_wall_shear_rate), cmocka_unit_test(test_momentum_balance),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
