/* Unit tests of the Tait equation of state, include/hbsph/eos.h, against PHYSICS.md:
     p = (rho0 c0^2 / gamma) ((rho/rho0)^gamma - 1) + p_background. */
#include "hbsph_check.h"
#include <hbsph/eos.h>

/* A benchmark-like fluid (rho0 = 1, c0 = 10 U_max ~ 11) and a water-like one with a background pressure. */
static const HbsphEOS eos_list[] = {
    {1.0, 11.0, 7.0, 0.0},
    {1000.0, 40.0, 7.0, 2.0e4},
    {1.2, 340.0, 1.4, 1.0e5},
    {1000.0, 40.0, 1.4, 3.0e3},
};
#define NEOS (sizeof eos_list / sizeof eos_list[0])

static double ref_B(const HbsphEOS *e)
{
  return e->rho0 * e->c0 * e->c0 / e->gamma;
}

static void test_pressure_at_rest_density(void **state)
{
  (void)state;
  /* At rho = rho0 the bracket is (1 - 1) = 0 exactly in IEEE arithmetic (x = 1, x^gamma = 1), so the
     pressure is exactly p_background: tolerance 0. */
  for (size_t i = 0; i < NEOS; i++) assert_true(HbsphEOSPressure(&eos_list[i], eos_list[i].rho0) == eos_list[i].p_background);
}

static void test_pressure_closed_form(void **state)
{
  (void)state;
  /* Against B (pow(rho/rho0, gamma) - 1) + p_b. The header multiplies x^7 out instead of calling pow,
     a few ulps apart; the subtraction of 1 turns that into an absolute error ~ 1e-16 x^gamma B. The
     check is absolute, 1e-13 (B + |p_b|), which also covers the rounding of adding p_b. */
  const double ratios[] = {0.9, 0.98, 0.999, 1.001, 1.01, 1.05, 1.3};
  for (size_t i = 0; i < NEOS; i++) {
    const HbsphEOS *e = &eos_list[i];
    for (size_t j = 0; j < sizeof ratios / sizeof ratios[0]; j++) {
      const double rho = ratios[j] * e->rho0;
      const double ref = ref_B(e) * (pow(ratios[j], e->gamma) - 1.0) + e->p_background;
      CHECK_ABS(HbsphEOSPressure(e, rho), ref, 1e-13 * (ref_B(e) * pow(ratios[j], e->gamma) + fabs(e->p_background)));
    }
  }
  /* One hand-computed value: rho0 = 1, c0 = 11, gamma = 7, rho = 1.01: B = 121/7,
     1.01^7 = 1.07213535210701 (exact, 14 decimals), p = 121/7 * 0.07213535210701 = 1.246911086421172...
     (decimal arithmetic); 1e-13 relative. */
  CHECK_REL(HbsphEOSPressure(&eos_list[0], 1.01), 1.2469110864211729, 1e-13);
}

static void test_density_round_trip(void **state)
{
  (void)state;
  /* rho -> p -> rho. Error analysis: p carries an absolute error ~ eps (B x^gamma + |p_b|); the inverse
     forms base = (p - p_b)/B + 1 ~ x^gamma with an error of a few eps (1 + |p_b|/B), and the 1/gamma
     power divides the relative error by gamma. With |p_b|/B <= 2 here the round trip is good to a few
     1e-16; tolerance 1e-13 relative (brief), i.e. hundreds of ulps of margin. */
  const double ratios[] = {0.5, 0.9, 0.99, 0.9999, 1.0, 1.0001, 1.01, 1.1, 2.0};
  for (size_t i = 0; i < NEOS; i++) {
    const HbsphEOS *e = &eos_list[i];
    for (size_t j = 0; j < sizeof ratios / sizeof ratios[0]; j++) {
      const double rho = ratios[j] * e->rho0;
      CHECK_REL(HbsphEOSDensity(e, HbsphEOSPressure(e, rho)), rho, 1e-13);
    }
    /* and p -> rho -> p on the pressure side: absolute, relative to the pressure scale B */
    const double ps[] = {-0.5, -0.01, 0.0, 0.3, 5.0};
    for (size_t j = 0; j < sizeof ps / sizeof ps[0]; j++) {
      const double p = e->p_background + ps[j] * ref_B(e);
      CHECK_ABS(HbsphEOSPressure(e, HbsphEOSDensity(e, p)), p, 1e-13 * (ref_B(e) * (1.0 + fabs(ps[j])) + fabs(e->p_background)));
    }
  }
}

static void test_sound_speed(void **state)
{
  (void)state;
  for (size_t i = 0; i < NEOS; i++) {
    const HbsphEOS *e = &eos_list[i];
    /* c(rho0) = c0: pow(1, .) = 1 exactly; 1e-15 relative */
    CHECK_REL(HbsphEOSSoundSpeed(e, e->rho0), e->c0, 1e-15);
    /* c^2 = dp/drho checked against a central difference of the pressure itself, step d = 1e-5 rho0:
       truncation d^2/6 p''' / p' ~ (1e-5)^2 gamma^2/6 ~ 1e-9 relative; round-off
       eps (B x^gamma + |p_b|) / (d p') ~ 1e-16 (1 + 2 gamma) / (1e-5 gamma) ~ 2e-11. Tolerance 1e-8. */
    const double ratios[] = {0.95, 1.0, 1.02, 1.2};
    for (size_t j = 0; j < sizeof ratios / sizeof ratios[0]; j++) {
      const double rho = ratios[j] * e->rho0, d = 1e-5 * e->rho0;
      const double dpdrho = (HbsphEOSPressure(e, rho + d) - HbsphEOSPressure(e, rho - d)) / (2.0 * d);
      const double c      = HbsphEOSSoundSpeed(e, rho);
      CHECK_REL(c * c, dpdrho, 1e-8);
    }
  }
}

static void test_below_tension(void **state)
{
  (void)state;
  /* The EOS cannot produce p < p_b - B (that is rho = 0); such pressures map to zero density, and at
     the limit itself base = 0 gives 0 as well. Exact zeros. */
  for (size_t i = 0; i < NEOS; i++) {
    const HbsphEOS *e = &eos_list[i];
    const double B    = ref_B(e);
    assert_true(HbsphEOSDensity(e, e->p_background - B) == 0.0);
    assert_true(HbsphEOSDensity(e, e->p_background - 1.5 * B) == 0.0);
    assert_true(HbsphEOSDensity(e, e->p_background - 1e6 * B) == 0.0);
    /* rho = 0 is the tension limit of the forward map (to rounding of B + p_b) */
    CHECK_ABS(HbsphEOSPressure(e, 0.0), e->p_background - B, 1e-15 * (B + fabs(e->p_background)));
    /* just above the limit the density is small but positive: base = 1e-6 -> rho = rho0 1e-6^(1/gamma);
       relative 1e-8 because base = (p - p_b)/B + 1 loses ~1e-16/1e-6 = 1e-10 to cancellation. */
    const double rho = HbsphEOSDensity(e, e->p_background - B * (1.0 - 1e-6));
    assert_true(rho > 0.0);
    CHECK_REL(rho, e->rho0 * pow(1e-6, 1.0 / e->gamma), 1e-8);
  }
}

static void test_elastic_energy(void **state)
{
  (void)state;
  /* HbsphEOSElasticEnergy, the integral of (p - p_b)/rho^2 from rho0, against: its value at rho0 (exactly 0:
     x = 1 makes both brackets 0 in IEEE arithmetic), its derivative (p - p_b)/rho^2 by a central difference
     with step d = 1e-5 rho0 away from rho0 (truncation d^2 e3/6 over e', e3 the third derivative, ~ 1e-10
     gamma^2 / |x - 1| <= 3e-7 at |x - 1| >= 0.02; round-off eps/d ~ 1e-11 over e' >= 0.02 c0^2/rho0:
     tolerance 1e-6 relative), and the acoustic limit (p - p_b)^2/(2 rho0^2 c0^2) at x = 1 + 1e-4, from which
     it differs by about (gamma - 1 - 2/3) (x - 1) for gamma = 7 (the cubic terms of both expansions): 1e-3
     relative. gamma = 1 takes the logarithm's branch, which gamma = 1 + 1e-12 must meet. */
  const HbsphEOS extra[] = {{1000.0, 40.0, 1.0, 0.0}};
  for (size_t i = 0; i < NEOS + 1; i++) {
    const HbsphEOS *e = i < NEOS ? &eos_list[i] : &extra[0];
    assert_true(HbsphEOSElasticEnergy(e, e->rho0) == 0.0);
    const double ratios[] = {0.8, 0.98, 1.02, 1.1, 1.5};
    for (size_t j = 0; j < sizeof ratios / sizeof ratios[0]; j++) {
      const double rho = ratios[j] * e->rho0, d = 1e-5 * e->rho0;
      const double de  = (HbsphEOSElasticEnergy(e, rho + d) - HbsphEOSElasticEnergy(e, rho - d)) / (2.0 * d);
      CHECK_REL(de, (HbsphEOSPressure(e, rho) - e->p_background) / (rho * rho), 1e-6);
      assert_true(HbsphEOSElasticEnergy(e, rho) > 0.0); /* convex about rho0: positive on both sides */
    }
    if (e->gamma == 1.0) {
      /* gamma just above 1: the expm1 form tends to the logarithm's (the quotient (x^(gamma-1) - 1)/(gamma - 1)
         would lose every digit to cancellation); the difference is O(gamma - 1) = 1e-12 relative: 1e-9 */
      const HbsphEOS near = {e->rho0, e->c0, 1.0 + 1e-12, e->p_background};
      for (size_t j = 0; j < sizeof ratios / sizeof ratios[0]; j++) CHECK_REL(HbsphEOSElasticEnergy(&near, ratios[j] * e->rho0), HbsphEOSElasticEnergy(e, ratios[j] * e->rho0), 1e-9);
    }
    if (e->gamma == 7.0) {
      const double rho = (1.0 + 1e-4) * e->rho0, dp = HbsphEOSPressure(e, rho) - e->p_background;
      CHECK_REL(HbsphEOSElasticEnergy(e, rho), dp * dp / (2.0 * e->rho0 * e->rho0 * e->c0 * e->c0), 1e-3);
    }
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_pressure_at_rest_density), cmocka_unit_test(test_pressure_closed_form), cmocka_unit_test(test_density_round_trip), cmocka_unit_test(test_sound_speed), cmocka_unit_test(test_below_tension), cmocka_unit_test(test_elastic_energy),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
