/* Unit tests of the pure free-surface functions, include/hbsph/free_surface.h, against closed forms. */
#include "hbsph_check.h"
#include <hbsph/free_surface.h>

/* a reproducible pseudo-random number in [-1, 1) */
static double Rand(unsigned *s)
{
  *s = *s * 1664525u + 1013904223u;
  return 2.0 * (*s >> 8) / 16777216.0 - 1.0;
}

/* The smallest eigenvalue of the symmetric part against closed forms: diagonal matrices, a rotated
   diagonal one (eigenvalues known by construction), and the characteristic polynomial det(S - lambda I) = 0
   of random matrices. The trigonometric 3x3 formula loses about sqrt(eps) only for a double eigenvalue at
   the minimum (not tested there); elsewhere 1e-12 of the matrix's size. */
static void test_min_eigenvalue(void **state)
{
  unsigned  seed = 7;
  PetscReal M2[4] = {3.0, 0.0, 0.0, -2.0}, M3[9] = {4.0, 0, 0, 0, 0.5, 0, 0, 0, 2.0};
  (void)state;
  CHECK_ABS(HbsphSymMinEigenvalue(2, M2), -2.0, 1e-15);
  CHECK_ABS(HbsphSymMinEigenvalue(3, M3), 0.5, 1e-15);
  {
    /* R diag(0.3, 1.0) R^T with R a rotation by 0.7, plus an antisymmetric part that must not count */
    const PetscReal c = PetscCosReal(0.7), s = PetscSinReal(0.7), l0 = 0.3, l1 = 1.0;
    PetscReal       M[4] = {c * c * l0 + s * s * l1, c * s * (l0 - l1), c * s * (l0 - l1), s * s * l0 + c * c * l1};
    M[1] += 0.25;
    M[2] -= 0.25;
    CHECK_ABS(HbsphSymMinEigenvalue(2, M), 0.3, 1e-14);
  }
  for (int trial = 0; trial < 200; trial++) {
    PetscReal M[9], S[9], lam, det;
    for (int k = 0; k < 9; k++) M[k] = Rand(&seed);
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) S[a * 3 + b] = 0.5 * (M[a * 3 + b] + M[b * 3 + a]);
    lam = HbsphSymMinEigenvalue(3, M);
    for (int k = 0; k < 3; k++) S[k * 3 + k] -= lam;
    det = S[0] * (S[4] * S[8] - S[5] * S[7]) - S[1] * (S[3] * S[8] - S[5] * S[6]) + S[2] * (S[3] * S[7] - S[4] * S[6]);
    CHECK_ABS(det, 0.0, 1e-12);
    /* and it is the smallest: S - lambda I is positive semi-definite (its diagonal entries are >= 0) */
    for (int k = 0; k < 3; k++) assert_true(S[k * 3 + k] >= -1e-12);
  }
}

/* The floored inverse: the exact inverse where lambda >= floor; where the matrix is near singular, the
   inverse of M + (floor - lambda) I, bounded by 1/floor in norm (tested on every unit vector of a
   singular rank-1 matrix: |Minv v| <= |v| / floor). */
static void test_floored_inverse(void **state)
{
  PetscReal M[4] = {0.9, 0.1, -0.05, 0.8}, Minv[4], lam;
  (void)state;
  lam = HbsphRenormalisationInverse(2, M, HBSPH_FS_LAMBDA_FLOOR, Minv);
  assert_true(lam > HBSPH_FS_LAMBDA_FLOOR);
  /* M Minv = I */
  CHECK_ABS(M[0] * Minv[0] + M[1] * Minv[2], 1.0, 1e-15);
  CHECK_ABS(M[0] * Minv[1] + M[1] * Minv[3], 0.0, 1e-15);
  CHECK_ABS(M[2] * Minv[0] + M[3] * Minv[2], 0.0, 1e-15);
  CHECK_ABS(M[2] * Minv[1] + M[3] * Minv[3], 1.0, 1e-15);
  {
    /* a rank-1 matrix (an isolated pair of particles) in 3D */
    const PetscReal e[3] = {0.6, 0.0, 0.8};
    PetscReal       R1[9], Rinv[9];
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) R1[a * 3 + b] = 0.5 * e[a] * e[b];
    lam = HbsphRenormalisationInverse(3, R1, HBSPH_FS_LAMBDA_FLOOR, Rinv);
    /* a double eigenvalue 0 at the minimum: the trigonometric formula's acos near -1 keeps sqrt(eps) */
    CHECK_ABS(lam, 0.0, 1e-7);
    for (int k = 0; k < 3; k++) {
      PetscReal v2 = 0.0;
      for (int a = 0; a < 3; a++) v2 += Rinv[a * 3 + k] * Rinv[a * 3 + k];
      assert_true(PetscSqrtReal(v2) <= 1.0 / HBSPH_FS_LAMBDA_FLOOR * (1.0 + 1e-7));
    }
    /* the inverse of R1 + 0.2 I along e: 1/(0.5 + 0.2); across e: 1/0.2 */
    {
      PetscReal y[3] = {0, 0, 0};
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) y[a] += Rinv[a * 3 + b] * e[b];
      for (int a = 0; a < 3; a++) CHECK_ABS(y[a], e[a] / 0.7, 1e-7);
      CHECK_ABS(Rinv[4], 1.0 / 0.2, 1e-6); /* 1/(0.2 - lam): lam's 3e-9 error, times 25 */
    }
  }
}

/* The scan region of Marrone et al. with hs = 1 and n = +y: the disc of radius hs about T = (0, hs) for
   neighbours at least sqrt(2) hs away, the square turned by 45 degrees about T for nearer ones. */
static void test_scan_region(void **state)
{
  const PetscReal n[2] = {0.0, 1.0}, n3[3] = {0.0, 0.0, 1.0};
  (void)state;
  {
    const PetscReal above[2] = {0.0, 1.0}, side[2] = {1.0, 0.0}, below[2] = {0.0, -1.0}, diag[2] = {0.7, 0.6}, near[2] = {0.3, 0.8}, far[2] = {0.0, 1.9}, farside[2] = {1.2, 1.0};
    assert_true(HbsphFreeSurfaceInScan(2, n, above, 1.0));    /* the row above: covered */
    assert_false(HbsphFreeSurfaceInScan(2, n, side, 1.0));    /* the same row: |y.n| + |y.t| = 2 */
    assert_false(HbsphFreeSurfaceInScan(2, n, below, 1.0));   /* behind */
    assert_false(HbsphFreeSurfaceInScan(2, n, diag, 1.0));    /* |y.n| + |y.t| = 0.4 + 0.7 > 1 */
    assert_true(HbsphFreeSurfaceInScan(2, n, near, 1.0));     /* 0.2 + 0.3 < 1 */
    assert_true(HbsphFreeSurfaceInScan(2, n, far, 1.0));      /* |x| = 1.9 >= sqrt 2, |y| = 0.9 < 1 */
    assert_false(HbsphFreeSurfaceInScan(2, n, farside, 1.0)); /* |x| = 1.56, |y| = 1.2 */
  }
  {
    const PetscReal up[3] = {0.3, 0.2, 1.1}, flat[3] = {0.8, 0.6, 0.0};
    assert_true(HbsphFreeSurfaceInScan(3, n3, up, 1.0));
    assert_false(HbsphFreeSurfaceInScan(3, n3, flat, 1.0));
  }
}

static void test_remove_normal(void **state)
{
  const PetscReal n[3] = {0.0, 0.6, 0.8};
  PetscReal       v[3] = {1.0, 2.0, -1.0};
  (void)state;
  HbsphRemoveNormalComponent(3, n, v);
  CHECK_ABS(v[0], 1.0, 1e-15);
  CHECK_ABS(v[1] * n[1] + v[2] * n[2], 0.0, 1e-15);
  CHECK_ABS(v[1], 2.0 - 0.4 * 0.6, 1e-15); /* n . v = 1.2 - 0.8 = 0.4 */
  CHECK_ABS(v[2], -1.0 - 0.4 * 0.8, 1e-15);
}

/* The hydrostatic density: its Tait pressure is rho0 g depth (round trip through eos.h), and it is
   rho0 (1 + p/B)^(1/gamma) with B = rho0 c0^2/gamma (PHYSICS.md "Hydrostatic start"). */
static void test_hydrostatic_density(void **state)
{
  const HbsphEOS e = {1000.0, 20.0, 7.0, 0.0};
  (void)state;
  for (int k = 0; k <= 10; k++) {
    const PetscReal depth = 0.05 * k, rho = HbsphHydrostaticDensity(&e, 9.81, depth), p = 1000.0 * 9.81 * depth;
    CHECK_ABS(HbsphEOSPressure(&e, rho), p, 1e-9 * (p + 1.0));
    CHECK_REL(rho, 1000.0 * pow(1.0 + p / (1000.0 * 400.0 / 7.0), 1.0 / 7.0), 1e-14);
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_min_eigenvalue), cmocka_unit_test(test_floored_inverse), cmocka_unit_test(test_scan_region), cmocka_unit_test(test_remove_normal), cmocka_unit_test(test_hydrostatic_density),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
