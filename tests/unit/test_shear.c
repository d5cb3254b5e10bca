/* Unit tests of the shear rate, include/hbsph/shear.h, against PHYSICS.md "Rheology":
   gd = sqrt(2 D:D), D = (G + G^T)/2, G[a*dim + b] = d u_a / d x_b (S: -shear_rate_norm strain), and the
   gradient norm sqrt(G:G) (-shear_rate_norm gradient). */
#include "hbsph_check.h"
#include <hbsph/shear.h>

#define S HBSPH_SHEAR_NORM_STRAIN
#define GN HBSPH_SHEAR_NORM_GRADIENT

static void test_simple_shear(void **state)
{
  (void)state;
  /* u_x = g y: G[0][1] = g, all else 0; D_01 = D_10 = g/2, 2 D:D = g^2, gd = |g|, and G:G = g^2 too (either
     norm). Also shear in the other planes of 3D (u_y = g z, u_z = g x). 1e-15 relative: sqrt of a sum of
     four exact products. */
  const double gs[] = {16.0, -2.1, 1e-3, 3.7e4};
  for (int nm = 0; nm < 2; nm++) {
    for (size_t i = 0; i < sizeof gs / sizeof gs[0]; i++) {
      const double g = gs[i];
      double       G2[4] = {0, g, 0, 0};
      CHECK_REL(HbsphShearRate(nm ? GN : S, 2, G2), fabs(g), 1e-15);
      const int pairs[3][2] = {{0, 1}, {1, 2}, {2, 0}};
      for (int p = 0; p < 3; p++) {
        double G3[9]                      = {0};
        G3[pairs[p][0] * 3 + pairs[p][1]] = g;
        CHECK_REL(HbsphShearRate(nm ? GN : S, 3, G3), fabs(g), 1e-15);
      }
    }
  }
}

static void test_rigid_rotation(void **state)
{
  (void)state;
  /* An antisymmetric G (rigid rotation) has D = 0: each D entry is 0.5 (a + (-a)) = 0 exactly in IEEE,
     so gd = 0 exactly. */
  const double w = 2.7, G2[4] = {0, -w, w, 0};
  assert_true(HbsphShearRate(S, 2, G2) == 0.0);
  const double G3[9] = {0, -0.3, 1.2, 0.3, 0, -4.5, -1.2, 4.5, 0}; /* general rotation about (4.5, 1.2, 0.3) */
  assert_true(HbsphShearRate(S, 3, G3) == 0.0);
  /* Rotation superposed on simple shear does not change gd (only the symmetric part counts):
     u_x = g y plus a rotation w, G = [[0, g - w], [w, 0]]. Relative 1e-14. */
  const double g = 16.0, G2s[4] = {0, g - w, w, 0};
  CHECK_REL(HbsphShearRate(S, 2, G2s), g, 1e-14);
  double G3s[9];
  for (int a = 0; a < 9; a++) G3s[a] = G3[a];
  G3s[0 * 3 + 1] += g;
  CHECK_REL(HbsphShearRate(S, 3, G3s), g, 1e-14);
}

static void test_extension(void **state)
{
  (void)state;
  /* Planar extension G = diag(e, -e): 2 D:D = 4 e^2, gd = 2|e|. Uniaxial extension in 3D,
     diag(e, -e/2, -e/2): 2 D:D = 2 e^2 (1 + 1/4 + 1/4) = 3 e^2, gd = sqrt(3)|e|. Planar extension in 3D,
     diag(e, -e, 0): 2|e|. 1e-15 relative. */
  const double es[] = {0.5, -3.0};
  for (size_t i = 0; i < 2; i++) {
    const double e     = es[i];
    const double G2[4] = {e, 0, 0, -e}, G3u[9] = {e, 0, 0, 0, -e / 2, 0, 0, 0, -e / 2}, G3p[9] = {e, 0, 0, 0, -e, 0, 0, 0, 0};
    CHECK_REL(HbsphShearRate(S, 2, G2), 2.0 * fabs(e), 1e-15);
    CHECK_REL(HbsphShearRate(S, 3, G3u), sqrt(3.0) * fabs(e), 1e-15);
    CHECK_REL(HbsphShearRate(S, 3, G3p), 2.0 * fabs(e), 1e-15);
  }
  /* A general 2D gradient against the closed form 2 D:D = 2 (a^2 + d^2) + (b + c)^2 for G = [[a, b], [c, d]] */
  const double a = 0.3, b = -1.7, c = 0.4, d = 2.2, G[4] = {a, b, c, d};
  CHECK_REL(HbsphShearRate(S, 2, G), sqrt(2.0 * (a * a + d * d) + (b + c) * (b + c)), 1e-15);
}

/* Deterministic pseudo-random numbers in [-1, 1) (a 64-bit LCG; reproducible on every platform). */
static double lcg(uint64_t *s)
{
  *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
  return (double)(*s >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}

static void test_derivative_fd(void **state)
{
  (void)state;
  /* d gd / d G_ab against central differences, step 1e-6, for random non-symmetric G with O(1) entries.
     gd is smooth away from D = 0; |d^3 gd| ~ 1/gd^2 = O(1), so the truncation error is ~1e-12/6; round-off
     eps gd / 1e-6 ~ 1e-10. Tolerance 1e-8 absolute (the derivatives are O(1)). Twenty matrices per
     dimension, for each norm. */
  uint64_t seed = 20240611u;
  for (int nm = 0; nm < 2; nm++) {
    for (int dim = 2; dim <= 3; dim++)
      for (int trial = 0; trial < 20; trial++) {
        const HbsphShearNorm norm = nm ? GN : S;
        double               G[9], dG[9];
        for (int a = 0; a < dim * dim; a++) G[a] = lcg(&seed);
        HbsphShearRateDerivative(norm, dim, G, dG);
        for (int a = 0; a < dim * dim; a++) {
          const double h = 1e-6, g0 = G[a];
          G[a]            = g0 + h;
          const double fp = HbsphShearRate(norm, dim, G);
          G[a]            = g0 - h;
          const double fm = HbsphShearRate(norm, dim, G);
          G[a]            = g0;
          CHECK_ABS(dG[a], (fp - fm) / (2.0 * h), 1e-8);
        }
        /* Euler's theorem: gd is homogeneous of degree 1 in G, so sum_ab G_ab d gd/d G_ab = gd (1e-14) */
        double euler = 0.0;
        for (int a = 0; a < dim * dim; a++) euler += G[a] * dG[a];
        CHECK_REL(euler, HbsphShearRate(norm, dim, G), 1e-14);
        /* the change along a direction: the derivative's contraction with it (1e-13: sums of O(1) terms) */
        double V[9], dot = 0.0;
        for (int a = 0; a < dim * dim; a++) {
          V[a] = lcg(&seed);
          dot += dG[a] * V[a];
        }
        CHECK_ABS(HbsphShearRateChange(norm, dim, G, V), dot, 1e-13);
      }
  }
  /* At G = 0 gd is not differentiable; the header returns zeros (no NaN). */
  double Z[9] = {0}, dZ[9];
  for (int a = 0; a < 9; a++) dZ[a] = 1.0;
  for (int nm = 0; nm < 2; nm++) {
    HbsphShearRateDerivative(nm ? GN : S, 3, Z, dZ);
    for (int a = 0; a < 9; a++) assert_true(dZ[a] == 0.0);
    assert_true(HbsphShearRateChange(nm ? GN : S, 3, Z, dZ) == 0.0);
  }
}

static void test_gradient_norm(void **state)
{
  (void)state;
  /* -shear_rate_norm gradient, gd = sqrt(G:G), against closed forms (1e-15 relative: the square root of a
     sum of a few exact products; simple shear: test_simple_shear). */
  /* rigid rotation [[0, -w], [w, 0]]: sqrt(2)|w| where the strain norm gives 0 */
  const double w = 2.7, R2[4] = {0, -w, w, 0};
  CHECK_REL(HbsphShearRate(GN, 2, R2), sqrt(2.0) * w, 1e-15);
  assert_true(HbsphShearRate(S, 2, R2) == 0.0);
  /* planar extension diag(e, -e): sqrt(2)|e| (strain: 2|e|) */
  const double e = -3.0, E2[4] = {e, 0, 0, -e};
  CHECK_REL(HbsphShearRate(GN, 2, E2), sqrt(2.0) * fabs(e), 1e-15);
  /* any G: G:G = D:D + W:W = gd_strain^2 / 2 + W:W, D and W its symmetric and antisymmetric parts (3D,
     random entries; 1e-14: sums of nine O(1) products) */
  const double G[9] = {0.3, -1.7, 0.4, 2.2, -0.9, 1.1, 0.05, -0.6, 0.8};
  double       ww   = 0.0;
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      const double W = 0.5 * (G[a * 3 + b] - G[b * 3 + a]);
      ww += W * W;
    }
  const double gs = HbsphShearRate(S, 3, G);
  CHECK_REL(HbsphShearRate(GN, 3, G), sqrt(0.5 * gs * gs + ww), 1e-14);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_simple_shear),
      cmocka_unit_test(test_rigid_rotation),
      cmocka_unit_test(test_extension),
      cmocka_unit_test(test_derivative_fd),
      cmocka_unit_test(test_gradient_norm),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
