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

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_pressure_at_rest_density), cmocka_unit_test(test_pressure_closed_form), cmocka_unit_test(test_density_round_trip), cmocka_unit_test(test_sound_speed), cmocka_unit_test(test_below_tension),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
