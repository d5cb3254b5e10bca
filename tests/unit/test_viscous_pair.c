/* Unit tests of the Morris / Shao-Lo viscous pair coefficient, include/hbsph/viscous_pair.h, against
   PHYSICS.md "Viscous step":
     a_v,i = sum_j mu_ij K_ij (u_j - u_i),
     K_ij  = -4 m_j (r_ij . grad_i W_ij) / (rho_i (rho_i + rho_j) (r^2 + eta^2)),  r_ij . grad_i W_ij = F r^2,
   mu_ij the arithmetic (paper) or harmonic mean, eta = 0.01 h. */
#include "hbsph_check.h"
#include <hbsph/kernel.h>
#include <hbsph/viscous_pair.h>

/* F(r) = -(5 a_2 / h^2) (1 - q/2)^3 in 2D, written out independently of kernel.h */
static double ref_F2(double h, double r)
{
  const double q = r / h;
  return q >= 2.0 ? 0.0 : -5.0 * 7.0 / (4.0 * M_PI * h * h) / (h * h) * pow(1.0 - q / 2.0, 3);
}

static void test_K_closed_form(void **state)
{
  (void)state;
  /* K against 4 m_j |F| r^2 / (rho_i (rho_i + rho_j) (r^2 + eta^2)) with F from the closed form, for
     unequal densities so that rho_i and rho_j cannot be swapped unnoticed. 1e-13 relative. K >= 0
     inside the support (F < 0) and exactly 0 outside and at r = 0 (r^2 = 0, eta keeps it finite). */
  const double dx = 0.01, h = 1.5 * dx, eta2 = pow(0.01 * h, 2), m_j = 1.03 * dx * dx, rho_i = 1.02, rho_j = 0.97;
  const HbsphKernel k = HbsphKernelCreate(2, h);
  const double rs[]   = {0.05 * dx, 0.5 * dx, dx, sqrt(2.0) * dx, 2.0 * dx, sqrt(5.0) * dx, 2.9 * dx};
  for (size_t i = 0; i < sizeof rs / sizeof rs[0]; i++) {
    const double r = rs[i], F = HbsphKernelF(&k, r), K = HbsphViscousK(m_j, rho_i, rho_j, F, r * r, eta2);
    assert_true(F < 0.0);
    assert_true(K > 0.0);
    CHECK_REL(K, 4.0 * m_j * fabs(ref_F2(h, r)) * r * r / (rho_i * (rho_i + rho_j) * (r * r + eta2)), 1e-13);
  }
  /* a hand value: unit everything, F = -1, r^2 = 1, eta = 0: K = 4 / (1 * 2 * 1) = 2 */
  CHECK_REL(HbsphViscousK(1.0, 1.0, 1.0, -1.0, 1.0, 0.0), 2.0, 1e-15);
  /* outside the support and at r = 0 */
  assert_true(HbsphViscousK(m_j, rho_i, rho_j, HbsphKernelF(&k, 3.0 * dx), 9.0 * dx * dx, eta2) == 0.0);
  assert_true(HbsphViscousK(m_j, rho_i, rho_j, HbsphKernelF(&k, 0.0), 0.0, eta2) == 0.0);
  /* eta only regularises: at the nearest neighbour (r = dx = h/1.5) eta = 0.01 h shrinks K by the factor
     1/(1 + (0.015)^2) = 1 - 2.25e-4 (PHYSICS.md); 1e-13 relative */
  const double F1 = HbsphKernelF(&k, dx);
  CHECK_REL(HbsphViscousK(m_j, rho_i, rho_j, F1, dx * dx, eta2) / HbsphViscousK(m_j, rho_i, rho_j, F1, dx * dx, 0.0), 1.0 / (1.0 + 0.015 * 0.015), 1e-13);
}

static void test_means(void **state)
{
  (void)state;
  /* Closed forms (1e-15 relative): arithmetic (a + b)/2, harmonic 2ab/(a + b); for the benchmark
     contrast mu_max = 515.8 against 1 Pa s the harmonic mean is ~1.996, near the smaller viscosity. */
  const double a = 1.0, b = 515.8113883008419;
  CHECK_REL(HbsphViscosityPairMean(HBSPH_VISC_MEAN_ARITHMETIC, a, b), 258.40569415042095, 1e-15);
  CHECK_REL(HbsphViscosityPairMean(HBSPH_VISC_MEAN_HARMONIC, a, b), 2.0 * 515.8113883008419 / 516.8113883008419, 1e-15);
  const double pairs[][2] = {{1.0, 515.8}, {0.37, 0.37}, {2.5, 0.01}, {1e-6, 1e6}};
  for (size_t i = 0; i < sizeof pairs / sizeof pairs[0]; i++) {
    const double mi = pairs[i][0], mj = pairs[i][1];
    for (int mean = 0; mean < 2; mean++) {
      const HbsphViscosityMean M = mean ? HBSPH_VISC_MEAN_HARMONIC : HBSPH_VISC_MEAN_ARITHMETIC;
      /* symmetric in (i, j), so mu_ij = mu_ji and the pair term is antisymmetric */
      CHECK_REL(HbsphViscosityPairMean(M, mi, mj), HbsphViscosityPairMean(M, mj, mi), 1e-15);
      /* derivative in mu_i against a central difference. Harmonic: step d = 1e-6 mu_i; with
         s = mu_i + mu_j, f'''/f' = 6/s^2 so the truncation is d^2/s^2 <= 1e-12, round-off
         eps f / (d f') = eps s / (1e-6 mu_j) <= 2e-10 for these pairs. Arithmetic: linear, so no
         truncation, and the step 1e-6 s keeps round-off eps (s/2) / (d/2) ~ 1e-10 even for mu_i << mu_j.
         Tolerance 1e-8 relative. */
      const double d  = mean ? 1e-6 * mi : 1e-6 * (mi + mj);
      const double fd = (HbsphViscosityPairMean(M, mi + d, mj) - HbsphViscosityPairMean(M, mi - d, mj)) / (2.0 * d);
      CHECK_REL(HbsphViscosityPairMeanDerivative(M, mi, mj), fd, 1e-8);
    }
    /* harmonic <= arithmetic, equal when mu_i = mu_j (AM-HM) */
    assert_true(HbsphViscosityPairMean(HBSPH_VISC_MEAN_HARMONIC, mi, mj) <= HbsphViscosityPairMean(HBSPH_VISC_MEAN_ARITHMETIC, mi, mj) * (1.0 + 1e-15));
  }
  CHECK_REL(HbsphViscosityPairMean(HBSPH_VISC_MEAN_HARMONIC, 0.37, 0.37), 0.37, 1e-15);
}

static void test_morris_beta(void **state)
{
  (void)state;
  /* Closed forms of beta = min(beta_max, 1 + d_j/d_i) (exact in binary for these values) */
  assert_true(HbsphMorrisBeta(1.0, 1.0, 2.0) == 2.0);  /* first fluid row, first wall row below the surface */
  assert_true(HbsphMorrisBeta(2.0, 1.0, 2.0) == 1.5);
  assert_true(HbsphMorrisBeta(1.0, 0.0, 2.0) == 1.0);  /* wall particle on the surface: at rest, as the paper */
  assert_true(HbsphMorrisBeta(0.0, 1.0, 2.0) == 2.0);  /* fluid particle on the surface: the cap, no division */
  assert_true(HbsphMorrisBeta(0.25, 1.0, 2.0) == 2.0); /* capped */
  assert_true(HbsphMorrisBeta(0.25, 1.0, 1e9) == 5.0);
  /* Uncapped, the wall velocity u_j = (1 - beta) u_i continues a profile linear in the wall distance,
     u = a d, through the surface: u_j = -a d_j (the no-slip surface sits where u = 0). */
  const double a = 0.731, pts[][2] = {{0.3, 0.1}, {1.0, 2.0}, {0.05, 0.049}, {2.5, 0.0}};
  for (size_t k = 0; k < sizeof pts / sizeof pts[0]; k++) {
    const double di = pts[k][0], dj = pts[k][1];
    CHECK_REL((1.0 - HbsphMorrisBeta(di, dj, 1e9)) * a * di - (-a * dj) + 1.0, 1.0, 1e-15);
  }
}

static void test_pair_symmetry(void **state)
{
  (void)state;
  const double dx = 0.02, h = 1.5 * dx, eta2 = pow(0.01 * h, 2), m = 1.0 * dx * dx;
  const HbsphKernel k = HbsphKernelCreate(2, h);
  const double r = 1.3 * dx, F = HbsphKernelF(&k, r), mu_ij = HbsphViscosityPairMean(HBSPH_VISC_MEAN_ARITHMETIC, 0.8, 3.1);
  const double ui = 0.25, uj = -0.6;
  /* Equal masses, any densities: rho_i K_ij = rho_j K_ji = -4 m F r^2 / ((rho_i + rho_j)(r^2 + eta^2)),
     symmetric in i, j. 1e-15 relative (same operations in a different order). */
  const double rho_i = 1.04, rho_j = 0.95;
  const double Kij = HbsphViscousK(m, rho_i, rho_j, F, r * r, eta2), Kji = HbsphViscousK(m, rho_j, rho_i, F, r * r, eta2);
  CHECK_REL(rho_i * Kij, rho_j * Kji, 1e-15);
  /* Momentum: with equal masses and equal densities the pair forces cancel, m a_ij + m a_ji = 0. Scale of
     each term: m mu |K| |du|; tolerance 1e-15 of it (the two terms are the same product, negated). */
  const double K   = HbsphViscousK(m, 1.0, 1.0, F, r * r, eta2);
  const double fij = m * mu_ij * K * (uj - ui), fji = m * mu_ij * HbsphViscousK(m, 1.0, 1.0, F, r * r, eta2) * (ui - uj);
  CHECK_ABS(fij + fji, 0.0, 1e-15 * fabs(fij));
  assert_true(fij != 0.0);
  /* With unequal densities the PHYSICS.md form (1/rho_i outside, 1/(rho_i + rho_j) inside) does NOT
     cancel exactly: m a_ij + m a_ji = m mu_ij (u_j - u_i) (K_ij - K_ji), and K_ij - K_ji equals
     -4 m F r^2 / ((rho_i + rho_j)(r^2 + eta^2)) (1/rho_i - 1/rho_j). This checks that closed form (1e-12
     relative, the difference of two close numbers) and documents the size: a relative momentum error of
     |rho_j - rho_i| / rho_j, ~1% for a weakly compressible 1% density variation. */
  const double net = m * mu_ij * Kij * (uj - ui) + m * mu_ij * Kji * (ui - uj);
  const double ref = m * mu_ij * (uj - ui) * (-4.0 * m * F * r * r / ((rho_i + rho_j) * (r * r + eta2))) * (1.0 / rho_i - 1.0 / rho_j);
  CHECK_REL(net, ref, 1e-12);
  CHECK_REL(fabs(net) / fabs(m * mu_ij * Kij * (uj - ui)), fabs(rho_j - rho_i) / rho_j, 1e-12);
}

/* sum over a square (dim 2) or cubic (dim 3) lattice of spacing dx of K_ij (u_j - u_i), particle i at the
   node xi, equal masses m = rho dx^d, uniform density. Also returns sum |K_ij (u_j - u_i)| as a scale. */
static double lattice_operator(int dim, double dx, double rho, double eta_over_h, const double *xi, double (*u)(const double *), double *scale)
{
  const double h = 1.5 * dx, eta2 = pow(eta_over_h * h, 2), m = rho * pow(dx, dim);
  const HbsphKernel k = HbsphKernelCreate(dim, h);
  const int R         = 4;
  double s            = 0.0;
  *scale              = 0.0;
  for (int i = -R; i <= R; i++)
    for (int j = -R; j <= R; j++)
      for (int l = (dim == 3 ? -R : 0); l <= (dim == 3 ? R : 0); l++) {
        if (i == 0 && j == 0 && l == 0) continue;
        const double xj[3] = {xi[0] + i * dx, xi[1] + j * dx, xi[2] + (dim == 3 ? l * dx : 0.0)};
        const double r2    = (i * i + j * j + l * l) * dx * dx;
        const double term  = HbsphViscousK(m, rho, rho, HbsphKernelF(&k, sqrt(r2)), r2, eta2) * (u(xj) - u(xi));
        s += term;
        *scale += fabs(term);
      }
  return s;
}
static double u_y2(const double *x)
{
  return x[1] * x[1];
}
static double u_quad(const double *x)
{
  return x[0] * x[0] + 3.0 * x[1] * x[1] + x[0] * x[1] - 0.4 * x[0]; /* Laplacian 8 */
}
static double u_lin(const double *x)
{
  return 3.0 + 2.0 * x[1] - 0.5 * x[0] + 0.7 * x[2];
}

static void test_lattice_laplacian(void **state)
{
  (void)state;
  /* Morris operator consistency: mu sum_j K_ij (u_j - u_i) approximates (mu/rho) lap u. For the
     quadratic u_x(y) = y^2 that is 2 nu. In the continuum the identity is exact for any radial kernel
     (-2 int F y^2 dV = 2); on the h = 1.5 dx lattice it carries the lattice error of the second moment of
     F, measured -2.73e-3 (2D) and +5.2e-4 (3D) relative with eta = 0.01 h, independent of dx and of the
     node (the linear part 2 y_i (y_j - y_i) cancels by symmetry). Tolerance 5e-3 (about twice the
     measured 2D error; the brief expected 1-2%). A wrong factor (4 vs 2, a missing 1/rho_i with rho =
     1.3, eta in place of eta^2) is off by 30% or more, and even eta = 0.1 h instead of 0.01 h is off by
     1.5% (checked below). Particle i at y_i = 7 dx. */
  const double mu = 0.7, rho = 1.3, nu = mu / rho;
  for (int dim = 2; dim <= 3; dim++) {
    const double xi[3] = {0.0, 7 * 0.013, 0.0};
    double scale;
    const double a = mu * lattice_operator(dim, 0.013, rho, 0.01, xi, u_y2, &scale);
    CHECK_REL(a, 2.0 * nu, 5e-3);
  }
  /* a general 2D quadratic with a cross term and a linear part: lap = 2 + 6 = 8 */
  {
    const double xi[3] = {0.3, -0.2, 0.0};
    double scale;
    CHECK_REL(mu * lattice_operator(2, 0.05, rho, 0.01, xi, u_quad, &scale), 8.0 * nu, 5e-3);
  }
  /* a linear field gives 0 to round-off: relative to the sum of |terms|, 1e-13 */
  for (int dim = 2; dim <= 3; dim++) {
    const double xi[3] = {0.11, 0.4, -0.3};
    double scale;
    const double s = lattice_operator(dim, 0.02, rho, 0.01, xi, u_lin, &scale);
    CHECK_ABS(s, 0.0, 1e-13 * scale);
  }
  /* PHYSICS.md: the often-quoted eta = 0.1 h shrinks the nearest-neighbour coefficients by ~2% (factor
     1/(1 + 0.15^2) = 0.978) and leaves a resolution-independent error; measured -1.51% for the 2D
     lattice (the further neighbours shrink less). Check it lies between 1% and 2.5% low. */
  {
    const double xi[3] = {0.0, 0.0, 0.0};
    double scale;
    const double err = mu * lattice_operator(2, 0.013, rho, 0.1, xi, u_y2, &scale) / (2.0 * nu) - 1.0;
    assert_true(err < -0.01 && err > -0.025);
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_K_closed_form),
      cmocka_unit_test(test_means),
      cmocka_unit_test(test_morris_beta),
      cmocka_unit_test(test_pair_symmetry),
      cmocka_unit_test(test_lattice_laplacian),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
