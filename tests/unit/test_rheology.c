/* Unit tests of the generalised-Newtonian models, include/hbsph/rheology.h, against PHYSICS.md
   "Rheology": mu_eff = k gd^(n-1) + tau0/gd for gd >= gd0, held at its gd0 value below (bi-viscosity),
   Newtonian / power law / Bingham as special cases, Papanastasiou tau0 (1 - exp(-m gd))/gd, and
   Bercovier-Engelman k s^(n-1) + tau0/s, s = sqrt(gd^2 + gd0^2). */
#include "hbsph_check.h"
#include <hbsph/rheology.h>

/* The benchmark fluid (k = 0.5 Pa s^n, n = 0.5, tau0 = 0.5 Pa, gd0 = 1e-3 1/s), m = 1e3 s for
   Papanastasiou (1/m = gd0, the usual pairing). */
static const HbsphRheologyParams bench = {0.5, 0.5, 0.5, 1e-3, 1e3};

typedef struct {
  const char *name;
  HbsphRheologyFn fn;
} Model;
static const Model models[] = {
    {"Newtonian", HbsphRheologyNewtonian}, {"PowerLaw", HbsphRheologyPowerLaw}, {"Bingham", HbsphRheologyBingham}, {"HerschelBulkley", HbsphRheologyHerschelBulkley}, {"Papanastasiou", HbsphRheologyPapanastasiou},
};
#define NMODELS (sizeof models / sizeof models[0])

/* Closed forms, written with pow() and exp() straight from PHYSICS.md (valid for gd >= gd0). */
static double ref_mu(size_t model, const HbsphRheologyParams *p, double gd)
{
  switch (model) {
  case 0:
    return p->k;
  case 1:
    return p->k * pow(gd, p->n - 1.0);
  case 2:
    return p->k + p->tau0 / gd;
  case 3:
    return p->k * pow(gd, p->n - 1.0) + p->tau0 / gd;
  default:
    return p->k * pow(gd, p->n - 1.0) + p->tau0 * (1.0 - exp(-p->m * gd)) / gd;
  }
}

static double mu_of(HbsphRheologyFn fn, const HbsphRheologyParams *p, double gd)
{
  double mu, dmu;
  fn(p, gd, &mu, &dmu);
  return mu;
}
static double dmu_of(HbsphRheologyFn fn, const HbsphRheologyParams *p, double gd)
{
  double mu, dmu;
  fn(p, gd, &mu, &dmu);
  return dmu;
}

/* Shear rates above gd0, spanning the benchmark (wall shear rate 16 1/s). The smallest, 0.05, keeps
   m gd = 50 so 1 - exp(-m gd) in the reference is accurate (no expm1 needed). */
static const double gds[] = {0.05, 0.3, 1.0, 4.7, 16.0, 250.0};
#define NGD (sizeof gds / sizeof gds[0])

static void test_closed_forms(void **state)
{
  (void)state;
  /* Two parameter sets: the benchmark (shear thinning) and a shear-thickening one (n = 1.6) so that a
     sign error in (n - 1) shows. Tolerance 1e-13 relative: pow vs pow plus a few roundings. */
  const HbsphRheologyParams sets[] = {bench, {2.3, 1.6, 0.8, 1e-2, 50.0}};
  for (size_t s = 0; s < 2; s++)
    for (size_t m = 0; m < NMODELS; m++)
      for (size_t i = 0; i < NGD; i++) CHECK_REL(mu_of(models[m].fn, &sets[s], gds[i]), ref_mu(m, &sets[s], gds[i]), 1e-13);
  /* one hand value per model at gd = 4 (benchmark): k, k/2, k + tau0/4, k/2 + tau0/4, and for
     Papanastasiou with m = 1e3 the exponential is ~e^-4000 = 0, so it equals Herschel-Bulkley */
  const double hand[] = {0.5, 0.25, 0.625, 0.375, 0.375};
  for (size_t m = 0; m < NMODELS; m++) CHECK_REL(mu_of(models[m].fn, &bench, 4.0), hand[m], 1e-15);
}

static void test_derivative_fd(void **state)
{
  (void)state;
  /* dmu/dgd against central differences with step d = 1e-5 gd (all stencil points >= 10 gd0, away from
     the kink; for Papanastasiou m gd >= 50, far from the series switch at m gd = 1e-4).
     Truncation: d^2/6 mu''' / mu' ~ (1e-5)^2 / 6 x O(10) ~ 2e-10 relative (mu is a sum of powers of gd,
     so mu''' / mu' ~ O(1)/gd^2). Round-off: eps mu / (d |mu'|) ~ 1e-16 / 1e-5 x (mu / (gd |mu'|)); for
     Bingham at large gd mu/(gd |mu'|) = (k gd + tau0)/tau0 ~ 250, so ~3e-9. Tolerance 1e-6 relative to
     |dmu| plus 1e-9 mu/gd for the Newtonian dmu = 0 (the FD of a constant is exactly 0 there). */
  const HbsphRheologyParams sets[] = {bench, {2.3, 1.6, 0.8, 1e-2, 50.0}};
  for (size_t s = 0; s < 2; s++)
    for (size_t m = 0; m < NMODELS; m++)
      for (size_t i = 0; i < NGD; i++) {
        const double gd = gds[i] < 10.0 * sets[s].gamma0 ? 10.0 * sets[s].gamma0 : gds[i], d = 1e-5 * gd;
        const double fd  = (mu_of(models[m].fn, &sets[s], gd + d) - mu_of(models[m].fn, &sets[s], gd - d)) / (2.0 * d);
        const double dmu = dmu_of(models[m].fn, &sets[s], gd);
        CHECK_ABS(dmu, fd, 1e-6 * fabs(dmu) + 1e-9 * mu_of(models[m].fn, &sets[s], gd) / gd);
      }
  /* Papanastasiou's yield term stays smooth below gd0: there the derivative is the yield part's alone,
     checked the same way at gd = 0.5 gd0 and 0.2 gd0 (m gd = 0.5, 0.2; step 1e-5 gd keeps the stencil
     below gd0). */
  for (int i = 0; i < 2; i++) {
    const double gd = (i == 0 ? 0.5 : 0.2) * bench.gamma0, d = 1e-5 * gd;
    const double fd  = (mu_of(HbsphRheologyPapanastasiou, &bench, gd + d) - mu_of(HbsphRheologyPapanastasiou, &bench, gd - d)) / (2.0 * d);
    const double dmu = dmu_of(HbsphRheologyPapanastasiou, &bench, gd);
    assert_true(dmu < 0.0);
    CHECK_ABS(dmu, fd, 1e-6 * fabs(dmu) + 1e-9 * mu_of(HbsphRheologyPapanastasiou, &bench, gd) / gd);
  }
}

static void test_continuity_at_gd0(void **state)
{
  (void)state;
  /* mu is continuous at gd0 (the cap is the value at gd0). Across gd0 (1 +- 1e-12) the smooth side moves
     by |mu'| gd0 1e-12 ~ (tau0/gd0) 1e-12 ~ mu 1e-12. Tolerance 1e-10 relative: a jump from a wrong cap
     (e.g. tau0/gd instead of tau0/gd0 below, or a missing power-law term) is O(1). */
  for (size_t m = 0; m < NMODELS; m++) {
    const double lo = mu_of(models[m].fn, &bench, bench.gamma0 * (1.0 - 1e-12));
    const double hi = mu_of(models[m].fn, &bench, bench.gamma0 * (1.0 + 1e-12));
    CHECK_REL(lo, hi, 1e-10);
  }
}

static void test_cap_below_gd0(void **state)
{
  (void)state;
  /* Power law, Bingham, Herschel-Bulkley: below gd0 mu is the constant mu(gd0) and dmu = 0, including
     gd = 0 (no division by zero). The header evaluates at g = gd0 in that branch; 1e-15 relative allows a
     different order of evaluation and its power-law factor without pow() (HbsphFlowPower, within 2 ulp). */
  const double below[] = {0.0, 1e-300, 1e-9, 0.3e-3, 0.999e-3};
  for (size_t m = 1; m <= 3; m++) {
    const double cap = ref_mu(m, &bench, bench.gamma0);
    for (size_t i = 0; i < sizeof below / sizeof below[0]; i++) {
      CHECK_REL(mu_of(models[m].fn, &bench, below[i]), cap, 1e-15);
      assert_true(dmu_of(models[m].fn, &bench, below[i]) == 0.0);
    }
  }
  /* Newtonian: k everywhere, dmu = 0 */
  for (size_t i = 0; i < sizeof below / sizeof below[0]; i++) {
    assert_true(mu_of(HbsphRheologyNewtonian, &bench, below[i]) == bench.k);
    assert_true(dmu_of(HbsphRheologyNewtonian, &bench, below[i]) == 0.0);
  }
  /* Papanastasiou: only the power-law part is capped: mu - tau0 (1 - e^-x)/gd = k gd0^(n-1) below gd0.
     Reference with -expm1 (exact to an ulp at small x); 1e-13 relative to mu. */
  for (size_t i = 2; i < sizeof below / sizeof below[0]; i++) {
    const double gd = below[i], x = bench.m * gd;
    const double mu = mu_of(HbsphRheologyPapanastasiou, &bench, gd);
    CHECK_ABS(mu - bench.tau0 * bench.m * (-expm1(-x) / x), bench.k * pow(bench.gamma0, bench.n - 1.0), 1e-13 * mu);
  }
}

static void test_mu_max_benchmark(void **state)
{
  (void)state;
  /* PHYSICS.md "Time step": mu_max = k gd0^(n-1) + tau0/gd0 = 0.5 / sqrt(1e-3) + 500 = 515.8113883008419
     (15.811388300841896 + 500) for the benchmark: 1e-13 relative, and ~516 as quoted. */
  const double mu_max = 0.5 / sqrt(1e-3) + 0.5 / 1e-3;
  CHECK_REL(mu_max, 515.8113883008419, 1e-15);
  CHECK_REL(mu_of(HbsphRheologyHerschelBulkley, &bench, bench.gamma0), 515.8113883008419, 1e-13);
  CHECK_REL(mu_of(HbsphRheologyHerschelBulkley, &bench, 0.0), 515.8113883008419, 1e-13);
  CHECK_ABS(mu_of(HbsphRheologyHerschelBulkley, &bench, 1e-6), 515.8, 0.05);
}

static void test_special_cases(void **state)
{
  (void)state;
  /* Each model is a special case of Herschel-Bulkley; compared over shear rates both sides of gd0 with
     1e-14 relative (same formulas up to evaluation order). The parameters deliberately carry the "wrong"
     n or tau0 so that a model that does not override them fails. */
  const double all[] = {0.0, 1e-4, 1e-3, 2e-3, 0.05, 1.0, 16.0, 250.0};
  for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
    const double gd       = all[i];
    HbsphRheologyParams p = bench, q = bench;
    double mu_a, dmu_a, mu_b, dmu_b;
    /* Herschel-Bulkley with n = 1 == Bingham (Bingham must ignore n = 0.5) */
    q.n = 1.0;
    HbsphRheologyHerschelBulkley(&q, gd, &mu_a, &dmu_a);
    HbsphRheologyBingham(&p, gd, &mu_b, &dmu_b);
    CHECK_REL(mu_a, mu_b, 1e-14);
    CHECK_ABS(dmu_a, dmu_b, 1e-14 * fabs(dmu_b));
    /* Herschel-Bulkley with tau0 = 0 == power law (power law must ignore tau0 = 0.5) */
    q      = bench;
    q.tau0 = 0.0;
    HbsphRheologyHerschelBulkley(&q, gd, &mu_a, &dmu_a);
    HbsphRheologyPowerLaw(&p, gd, &mu_b, &dmu_b);
    CHECK_REL(mu_a, mu_b, 1e-14);
    CHECK_ABS(dmu_a, dmu_b, 1e-14 * fabs(dmu_b));
    /* power law with n = 1 == Newtonian with the same k */
    q   = bench;
    q.n = 1.0;
    HbsphRheologyPowerLaw(&q, gd, &mu_a, &dmu_a);
    HbsphRheologyNewtonian(&q, gd, &mu_b, &dmu_b);
    CHECK_REL(mu_a, mu_b, 1e-14);
    CHECK_ABS(dmu_a, 0.0, 0.0);
    /* a non-integer n close to 1 must also approach Newtonian (exercises the pow branch): k g^(1e-9),
       g = max(gd, gd0), differs from k by k 1e-9 |ln g| <= 7e-9 k; tolerance 1e-8 */
    q.n = 1.0 + 1e-9;
    if (gd > 0.0) CHECK_REL(mu_of(HbsphRheologyPowerLaw, &q, gd), bench.k, 1e-8);
  }
}

static void test_papanastasiou_limits(void **state)
{
  (void)state;
  /* Large m: mu_P - mu_HB = -tau0 exp(-m gd)/gd exactly (same power-law part), so at gd well above 1/m it
     vanishes. Checked against that closed form (absolute 1e-14 mu: the difference of two O(mu) numbers)
     and, at m gd >= 1e3 where exp underflows below 1e-300, as equality. */
  const double ms[] = {1e1, 1e2, 1e3, 1e4, 1e5};
  for (size_t i = 0; i < sizeof ms / sizeof ms[0]; i++) {
    HbsphRheologyParams p  = bench;
    p.m                    = ms[i];
    const double gd_list[] = {0.02, 0.1, 1.0, 16.0};
    for (size_t j = 0; j < sizeof gd_list / sizeof gd_list[0]; j++) {
      const double gd = gd_list[j], mp = mu_of(HbsphRheologyPapanastasiou, &p, gd), mh = mu_of(HbsphRheologyHerschelBulkley, &p, gd);
      CHECK_ABS(mp - mh, -p.tau0 * exp(-p.m * gd) / gd, 1e-14 * mh);
      if (p.m * gd >= 1e3) CHECK_REL(mp, mh, 1e-15);
      /* the derivative converges as well: HB's dmu is -tau0/gd^2 + (n-1) k gd^(n-2) */
      if (p.m * gd >= 1e3) CHECK_REL(dmu_of(HbsphRheologyPapanastasiou, &p, gd), dmu_of(HbsphRheologyHerschelBulkley, &p, gd), 1e-13);
    }
  }
  /* gd -> 0: (1 - e^-x)/x -> 1, so mu -> k gd0^(n-1) + tau0 m, finite, and dmu -> -tau0 m^2 / 2.
     At gd = 0 exactly the series gives f = 1, f' = -1/2: 1e-15 relative. At gd = 1e-12 (x = 1e-9) the
     yield part differs from its limit by tau0 m x/2 = 2.5e-7 absolute, i.e. 5e-10 of mu; bound 1e-9. */
  const double limit = bench.k * pow(bench.gamma0, bench.n - 1.0) + bench.tau0 * bench.m;
  CHECK_REL(mu_of(HbsphRheologyPapanastasiou, &bench, 0.0), limit, 1e-15);
  CHECK_REL(dmu_of(HbsphRheologyPapanastasiou, &bench, 0.0), -0.5 * bench.tau0 * bench.m * bench.m, 1e-15);
  CHECK_REL(mu_of(HbsphRheologyPapanastasiou, &bench, 1e-12), limit, 1e-9);
  CHECK_REL(limit, 15.811388300841896 + 500.0, 1e-15); /* = mu_max of the bi-viscosity model when m = 1/gd0 */
}

static void test_papanastasiou_series_switch(void **state)
{
  (void)state;
  /* For x = m gd < 1e-4 the header uses f = 1 - x/2 + x^2/6 - x^3/24 and f' = -1/2 + x/3 - x^2/8; above, the closed
     forms (with expm1). The references are independent: f_ref = -expm1(-x)/x (correct to an ulp for all
     x) and f'_ref = -1/2 + x/3 - x^2/8 + x^3/30 (truncation x^4/144 < 1e-18 here). n = 1 so that the
     power-law part is the constant k and the yield part dominates both mu (tau0 m = 5 vs k = 0.5) and
     dmu (the whole derivative); with n = 0.5 at gd ~ 1e-5 the power-law derivative would be 3e5 times
     larger and hide the series.
     mu: the series truncation of f is x^4/120 < 1e-18 at the switch, so 1e-12 relative.
     dmu: the series f' truncation is x^3/30 = 3e-14; the closed branch just above the switch loses
     about eps/x = 2e-12 to cancellation in (x e^-x - (1 - e^-x)); tolerance 1e-11 relative. */
  HbsphRheologyParams p = bench;
  p.m                   = 10.0;
  p.n                   = 1.0;
  const double xs[]     = {1e-4 * (1.0 - 1e-9), 0.99e-4, 0.5e-4, 1e-4 * (1.0 + 1e-9), 1.01e-4, 2e-4};
  for (size_t i = 0; i < sizeof xs / sizeof xs[0]; i++) {
    const double x = xs[i], gd = x / p.m;
    const double f = -expm1(-x) / x, df = -0.5 + x / 3.0 - x * x / 8.0 + x * x * x / 30.0;
    CHECK_REL(mu_of(HbsphRheologyPapanastasiou, &p, gd), p.k + p.tau0 * p.m * f, 1e-12);
    CHECK_REL(dmu_of(HbsphRheologyPapanastasiou, &p, gd), p.tau0 * p.m * p.m * df, 1e-11);
  }
  /* and the two branches meet: mu just below and just above the switch agree to 1e-12 relative (the
     true change over dx = 2e-13 is ~1e-13 of mu) */
  const double gl = 1e-4 * (1.0 - 1e-9) / p.m, gh = 1e-4 * (1.0 + 1e-9) / p.m;
  CHECK_REL(mu_of(HbsphRheologyPapanastasiou, &p, gl), mu_of(HbsphRheologyPapanastasiou, &p, gh), 1e-12);
}

static void test_bercovier_engelman(void **state)
{
  (void)state;
  /* mu = k s^(n-1) + tau0 / s, s = sqrt(gd^2 + gd0^2) (Bercovier & Engelman 1980, include/hbsph/rheology.h),
     on both parameter sets, at shear rates below, at and above gd0 and at 0. */
  const HbsphRheologyParams sets[] = {bench, {2.3, 1.6, 0.8, 1e-2, 50.0}};
  const double              all[]  = {0.0, 1e-9, 1e-4, 1e-3, 2e-3, 1e-2, 0.05, 1.0, 16.0, 250.0};
  for (size_t k = 0; k < 2; k++) {
    const HbsphRheologyParams *p = &sets[k];
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
      const double gd = all[i], s = sqrt(gd * gd + p->gamma0 * p->gamma0);
      /* closed form with pow() and sqrt(): 1e-13 relative (a few roundings) */
      CHECK_REL(mu_of(HbsphRheologyBercovierEngelman, p, gd), p->k * pow(s, p->n - 1.0) + p->tau0 / s, 1e-13);
      /* dmu/dgd against central differences with step d = 1e-5 max(gd, gd0): the model is smooth, so the
         stencil may straddle gd0 (no kink), and at gd = 0 both sides give dmu = 0. Truncation d^2/6 times
         the third derivative, ~ mu / s^3, gives ~2e-11 of mu/s; round-off eps mu / d ~ 1e-11 mu/s.
         Tolerance 1e-6 |dmu| plus 1e-9 mu/s. */
      const double d  = 1e-5 * (gd > p->gamma0 ? gd : p->gamma0);
      const double fd = (mu_of(HbsphRheologyBercovierEngelman, p, gd + d) - mu_of(HbsphRheologyBercovierEngelman, p, gd - d)) / (2.0 * d);
      const double dm = dmu_of(HbsphRheologyBercovierEngelman, p, gd);
      CHECK_ABS(dm, fd, 1e-6 * fabs(dm) + 1e-9 * mu_of(HbsphRheologyBercovierEngelman, p, gd) / s);
      /* the unregularised limit: well above gd0 the relative difference from Herschel-Bulkley is at most
         max(1, |n - 1|) r^2 / 2, r = gd0/gd (first terms of (1 + r^2)^(-1/2) and (1 + r^2)^((n-1)/2)) */
      if (gd >= 10.0 * p->gamma0) {
        const double r = p->gamma0 / gd, mh = mu_of(HbsphRheologyHerschelBulkley, p, gd);
        assert_true(fabs(mu_of(HbsphRheologyBercovierEngelman, p, gd) / mh - 1.0) <= 0.5 * fmax(1.0, fabs(p->n - 1.0)) * r * r);
      }
    }
    /* gd = 0: the bi-viscosity cap's value and a zero derivative; (d mu/d gd)/gd tends to the finite
       ((n - 1) k gd0^(n-1) - tau0 / gd0) / gd0^2, so the stress mu(gd) D is smooth at D = 0 (what Newton's
       linearisation needs; Papanastasiou's d mu/d gd tends to -tau0 m^2/2 there). At gd = 1e-9 gd0 the
       quotient differs from its limit by O(1e-18) relative: tolerance 1e-12. */
    CHECK_REL(mu_of(HbsphRheologyBercovierEngelman, p, 0.0), mu_of(HbsphRheologyHerschelBulkley, p, 0.0), 1e-14);
    assert_true(dmu_of(HbsphRheologyBercovierEngelman, p, 0.0) == 0.0);
    const double e = p->gamma0, g = 1e-9 * e;
    CHECK_REL(dmu_of(HbsphRheologyBercovierEngelman, p, g) / g, ((p->n - 1.0) * p->k * pow(e, p->n - 1.0) - p->tau0 / e) / (e * e), 1e-12);
  }
}

/* The power-law factor's fast paths (n = 1/2, 3/2, 2) against pow(g, n - 1) over 20 decades of g, and the
   general path (n = 0.3, 1.6) equal to it: 1/sqrt(g) rounds twice (the square root, the division), each
   correctly, so it is within 1 ulp of the exact power and pow() within about half an ulp: bound 2 ulp
   (4.5e-16 relative); a wrong exponent (g^(-1/2) for g^(1/2)) is off by orders of magnitude. */
static void test_flow_power(void **state)
{
  const double ns[] = {0.5, 1.5, 2.0, 0.3, 1.6};
  (void)state;
  for (size_t a = 0; a < sizeof ns / sizeof ns[0]; a++)
    for (double g = 1.234567e-10; g < 1e10; g *= 3.7) {
      const double ref = pow(g, ns[a] - 1.0), fast = HbsphFlowPower(g, ns[a]);
      if (a >= 3) CHECK_ABS(fast, ref, 0.0);
      else CHECK_REL(fast, ref, 4.5e-16);
    }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_closed_forms),     cmocka_unit_test(test_derivative_fd), cmocka_unit_test(test_continuity_at_gd0),    cmocka_unit_test(test_cap_below_gd0),
      cmocka_unit_test(test_mu_max_benchmark), cmocka_unit_test(test_special_cases), cmocka_unit_test(test_papanastasiou_limits), cmocka_unit_test(test_papanastasiou_series_switch),
      cmocka_unit_test(test_bercovier_engelman), cmocka_unit_test(test_flow_power),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
