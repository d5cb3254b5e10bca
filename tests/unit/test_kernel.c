/* Unit tests of the quintic Wendland kernel, include/hbsph/kernel.h, against PHYSICS.md "Kernel":
     W(q) = a_d (1 - q/2)^4 (2q + 1),  a_2 = 7/(4 pi h^2),  a_3 = 21/(16 pi h^3),  q = r/h <= 2,
     dW/dr = -(5 a_d / h) q (1 - q/2)^3,  F = (dW/dr)/r,  grad_i W_ij = F r_ij,  h = 1.5 dx. */
#include "hbsph_check.h"
#include <hbsph/kernel.h>

/* Independent closed forms written from PHYSICS.md with pow(), not with the header's code. */
static double ref_alpha(int dim, double h)
{
  return dim == 2 ? 7.0 / (4.0 * M_PI * pow(h, 2)) : 21.0 / (16.0 * M_PI * pow(h, 3));
}
static double ref_W(int dim, double h, double r)
{
  const double q = r / h;
  return q >= 2.0 ? 0.0 : ref_alpha(dim, h) * pow(1.0 - q / 2.0, 4) * (2.0 * q + 1.0);
}
static double ref_dWdr(int dim, double h, double r)
{
  const double q = r / h;
  return q >= 2.0 ? 0.0 : -5.0 * ref_alpha(dim, h) / h * q * pow(1.0 - q / 2.0, 3);
}

/* Midpoint-rule quadrature of W over a cell-centred lattice of spacing h/nper covering the support.
   By Poisson summation the error of a lattice sum of a compactly supported function is the sum of its
   Fourier transform at the non-zero reciprocal-lattice points; the Wendland C2 kernel's transform
   decays like |k|^-(d+3), so the error is O((dx/h)^(d+3)): measured -8.0e-9, -2.5e-10, -8.0e-12 at
   h/dx = 20, 40, 80 in 2D (ratio 32 = 2^5) and -2.4e-10, -5.2e-12 at 20, 40 in 3D (ratio ~50-64). */
static double lattice_integral_W(int dim, double h, int nper)
{
  const HbsphKernel k = HbsphKernelCreate(dim, h);
  const double dx     = h / nper;
  const int R         = 2 * nper; /* cells [-R, R) cover [-2h, 2h] */
  double s            = 0.0;
  for (int i = -R; i < R; i++)
    for (int j = -R; j < R; j++)
      for (int l = (dim == 3 ? -R : 0); l < (dim == 3 ? R : 1); l++) {
        const double x = (i + 0.5) * dx, y = (j + 0.5) * dx, z = dim == 3 ? (l + 0.5) * dx : 0.0;
        s += HbsphKernelW(&k, sqrt(x * x + y * y + z * z));
      }
  return s * pow(dx, dim);
}

static void test_normalisation_2d(void **state)
{
  (void)state;
  /* Tolerance 1e-8: the h/40 lattice error is 2.5e-10 (see above), so 1e-8 leaves a 40x margin for
     other h, yet any error in a_2 or in the polynomial (which would be O(1e-2) or larger) fails.
     A non-unit h checks the h^-2 scaling of a_2. */
  CHECK_ABS(lattice_integral_W(2, 1.0, 40), 1.0, 1e-8);
  CHECK_ABS(lattice_integral_W(2, 0.037, 40), 1.0, 1e-8);
}

static void test_normalisation_3d(void **state)
{
  (void)state;
  /* Tolerance 1e-8: the h/40 lattice error in 3D is 5e-12 (O((dx/h)^6)); 1e-8 is far above it and far
     below any mistake in a_3. 160^3 = 4.1e6 kernel evaluations. */
  CHECK_ABS(lattice_integral_W(3, 1.0, 40), 1.0, 1e-8);
  CHECK_ABS(lattice_integral_W(3, 2.5, 40), 1.0, 1e-8);
}

static void test_values(void **state)
{
  (void)state;
  for (int dim = 2; dim <= 3; dim++) {
    const double h      = 0.013;
    const HbsphKernel k = HbsphKernelCreate(dim, h);
    /* W(0) = a_d, the normalisation constants of PHYSICS.md. 1e-14 relative: a few roundings. */
    CHECK_REL(k.alpha, ref_alpha(dim, h), 1e-14);
    CHECK_REL(HbsphKernelW(&k, 0.0), ref_alpha(dim, h), 1e-14);
    CHECK_REL(k.support, 2.0 * h, 1e-15);
    /* The polynomial at several q against pow()-based closed forms; 1e-13 relative: the header
       multiplies instead of calling pow, a few ulps apart (W near q=2 is small but still a product,
       no cancellation). */
    const double qs[] = {0.05, 0.3, 0.5, 1.0, 1.37, 1.8, 1.99};
    for (size_t i = 0; i < sizeof qs / sizeof qs[0]; i++) {
      const double r = qs[i] * h;
      CHECK_REL(HbsphKernelW(&k, r), ref_W(dim, h, r), 1e-13);
      CHECK_REL(HbsphKernelDWdr(&k, r), ref_dWdr(dim, h, r), 1e-13);
      CHECK_REL(HbsphKernelF(&k, r), ref_dWdr(dim, h, r) / r, 1e-13);
    }
    /* F is finite at r = 0: the limit -(5 a_d / h^2). */
    CHECK_REL(HbsphKernelF(&k, 0.0), -5.0 * ref_alpha(dim, h) / (h * h), 1e-14);
    CHECK_ABS(HbsphKernelDWdr(&k, 0.0), 0.0, 0.0);
  }
}

static void test_gradient_fd(void **state)
{
  (void)state;
  /* Central differences of W with step eps = 1e-5 h. Truncation error eps^2/6 |W'''| with
     |W'''| ~ 10 a_d / h^3 gives ~2e-10 a_d/h; round-off ~ 1e-16 a_d / eps = 1e-11 a_d/h. Tolerance
     1e-8 a_d/h (a_d/h is the scale of dW/dr: max |dW/dr| ~ 1.1 a_d/h). r is kept away from 0 (W''' jumps
     there in the even extension) and from 2h (W is only C3 there, still smooth enough for the step). */
  for (int dim = 2; dim <= 3; dim++) {
    const double h      = 0.7;
    const HbsphKernel k = HbsphKernelCreate(dim, h);
    const double eps = 1e-5 * h, scale = k.alpha / h;
    const double qs[] = {0.1, 0.4, 0.75, 1.0, 1.3, 1.6, 1.9};
    for (size_t i = 0; i < sizeof qs / sizeof qs[0]; i++) {
      const double r  = qs[i] * h;
      const double fd = (HbsphKernelW(&k, r + eps) - HbsphKernelW(&k, r - eps)) / (2.0 * eps);
      CHECK_ABS(HbsphKernelDWdr(&k, r), fd, 1e-8 * scale);
      /* F(r) r is the radial derivative: the same FD check, now through F (so F is tested against W,
         not against DWdr, which is defined as F r). */
      CHECK_ABS(HbsphKernelF(&k, r) * r, fd, 1e-8 * scale);
      CHECK_ABS(HbsphKernelF(&k, r) * r, HbsphKernelDWdr(&k, r), 1e-15 * scale);
    }
  }
}

static void test_compact_support(void **state)
{
  (void)state;
  for (int dim = 2; dim <= 3; dim++) {
    const double h         = 0.2;
    const HbsphKernel k    = HbsphKernelCreate(dim, h);
    const double outside[] = {2.0 * h, 2.0 * h * (1.0 + 1e-12), 2.5 * h, 3.0 * h, 100.0 * h};
    for (size_t i = 0; i < sizeof outside / sizeof outside[0]; i++) {
      /* exactly zero: the header returns 0.0 for q >= 2 */
      assert_true(HbsphKernelW(&k, outside[i]) == 0.0);
      assert_true(HbsphKernelF(&k, outside[i]) == 0.0);
      assert_true(HbsphKernelDWdr(&k, outside[i]) == 0.0);
    }
    const double inside[] = {0.0, 0.01 * h, 0.5 * h, h, 1.5 * h, 1.99 * h, 2.0 * h * (1.0 - 1e-6)};
    for (size_t i = 0; i < sizeof inside / sizeof inside[0]; i++) {
      assert_true(HbsphKernelW(&k, inside[i]) > 0.0);
      assert_true(HbsphKernelF(&k, inside[i]) < 0.0); /* W decreases monotonically */
    }
    /* W is C3 at the support edge: W ~ a_d (5)(t)^4 with t = 1 - q/2, so at t = 1e-6 it is ~5e-24 a_d,
       continuous with the zero outside. Bound 1e-22 a_d. */
    assert_true(HbsphKernelW(&k, 2.0 * h * (1.0 - 1e-6)) < 1e-22 * k.alpha);
    /* W decreases: compare neighbouring radii */
    for (int i = 0; i < 200; i++) assert_true(HbsphKernelW(&k, i * 0.01 * h) > HbsphKernelW(&k, (i + 1) * 0.01 * h));
  }
}

static void test_support_is_3dx(void **state)
{
  (void)state;
  /* PHYSICS.md: h = 1.5 dx, so the support 2h reaches 3 dx: the third neighbour row sits exactly on the
     edge (W = 0) and the second is inside. */
  const double dx = 0.01, h = 1.5 * dx;
  const HbsphKernel k = HbsphKernelCreate(2, h);
  CHECK_REL(k.support, 3.0 * dx, 1e-15);
  assert_true(HbsphKernelW(&k, 2.0 * dx) > 0.0);
  assert_true(HbsphKernelW(&k, 2.0 * sqrt(2.0) * dx) > 0.0); /* diagonal (2,2) neighbour, 2.83 dx */
  assert_true(HbsphKernelW(&k, 3.0 * dx * (1.0 + 1e-14)) == 0.0);
  assert_true(HbsphKernelW(&k, sqrt(10.0) * dx) == 0.0); /* (3,1) neighbour is outside */
}

/* Sums over a square (dim = 2) or cubic (dim = 3) lattice of spacing dx around the point xi, V = dx^d:
   zeroth moment s0 = sum V W, first moment m1 = sum V (x_j - x_i) W, and the gradient matrix
   M = sum V r_ji (x) grad_i W_ij, with r_ji = x_j - x_i and grad_i W_ij = F(r) r_ij = -F(r) r_ji. */
static void lattice_moments(int dim, double dx, const double *xi, double *s0, double *m1, double *M)
{
  const HbsphKernel k = HbsphKernelCreate(dim, 1.5 * dx);
  const int R         = 5;
  const double V      = pow(dx, dim);
  *s0                 = 0.0;
  for (int a = 0; a < 3; a++) m1[a] = 0.0;
  for (int a = 0; a < 9; a++) M[a] = 0.0;
  for (int i = -R; i <= R; i++)
    for (int j = -R; j <= R; j++)
      for (int l = (dim == 3 ? -R : 0); l <= (dim == 3 ? R : 0); l++) {
        const double rji[3] = {i * dx - xi[0], j * dx - xi[1], dim == 3 ? l * dx - xi[2] : 0.0};
        const double r = sqrt(HbsphDot(dim, rji, rji)), W = HbsphKernelW(&k, r), F = HbsphKernelF(&k, r);
        *s0 += V * W;
        for (int a = 0; a < dim; a++) m1[a] += V * rji[a] * W;
        for (int a = 0; a < dim; a++)
          for (int b = 0; b < dim; b++) M[a * dim + b] += V * rji[a] * (-F * rji[b]);
      }
}

static void test_lattice_partition_of_unity(void **state)
{
  (void)state;
  /* sum_j V_j W(r_ij) on a lattice with h = 1.5 dx. Unlike the h/40 quadrature above this is a coarse
     lattice and the O((dx/h)^(d+3)) aliasing error is no longer small: measured at a lattice node
     +5.14e-3 (2D) and +3.14e-3 (3D), and +9.4e-6 at the off-node point (0.31, 0.17) dx in 2D (the
     sum oscillates over a cell). Tolerance 1e-2 (PHYSICS-level expectation; about twice the largest
     measured deviation); a wrong a_d or h/dx, or a missing nearest-neighbour shell (4 V W(dx) = 0.46
     in 2D), is off by far more. Odd moments vanish by symmetry at a node (round-off, 1e-14). */
  const double dx = 0.02;
  double s0, m1[3], M[9];
  for (int dim = 2; dim <= 3; dim++) {
    const double node[3] = {0.0, 0.0, 0.0};
    lattice_moments(dim, dx, node, &s0, m1, M);
    CHECK_ABS(s0, 1.0, 1e-2);
    assert_true(s0 > 1.0); /* measured sign at a node, both dimensions */
    for (int a = 0; a < dim; a++) CHECK_ABS(m1[a] / dx, 0.0, 1e-14);
  }
  /* Off a node the first moment is no longer zero by symmetry; measured |m1| <= 5.7e-4 h. Tolerance
     2e-3 h (the continuum value is exactly 0; a kernel that is not radially symmetric or a wrong
     support would give O(0.1 h)). */
  const double xi[3] = {0.31 * dx, 0.17 * dx, 0.0};
  lattice_moments(2, dx, xi, &s0, m1, M);
  CHECK_ABS(s0, 1.0, 1e-2);
  CHECK_ABS(m1[0] / (1.5 * dx), 0.0, 2e-3);
  CHECK_ABS(m1[1] / (1.5 * dx), 0.0, 2e-3);
}

static void test_lattice_gradient_identity(void **state)
{
  (void)state;
  /* sum_j V_j r_ji (x) grad_i W_ij -> I: in the continuum -int F(r) r r^T dV = -(1/d) int r W'(r) dV I = I
     (integration by parts). On the h = 1.5 dx lattice, measured diagonal - 1 = -2.60e-3 (2D, node),
     +6.19e-4 (3D, node), within 2.4e-3 (2D, off-node); off-diagonal 1e-17 at a node (symmetry) and
     1.16e-3 off-node. Tolerance 5e-3 (about twice the largest measured deviation): the renormalisation
     matrix L_i of PHYSICS.md is the inverse of this one, so a deviation of a few 1e-3 is what it
     corrects; a sign error or a transposed F r_ij would give -I or O(1) errors. */
  const double dx = 0.05;
  double s0, m1[3], M[9];
  for (int dim = 2; dim <= 3; dim++) {
    const double node[3] = {0.0, 0.0, 0.0};
    lattice_moments(dim, dx, node, &s0, m1, M);
    for (int a = 0; a < dim; a++)
      for (int b = 0; b < dim; b++) CHECK_ABS(M[a * dim + b], a == b ? 1.0 : 0.0, a == b ? 5e-3 : 1e-14);
  }
  const double xi[3] = {0.31 * dx, 0.17 * dx, 0.0};
  lattice_moments(2, dx, xi, &s0, m1, M);
  for (int a = 0; a < 2; a++)
    for (int b = 0; b < 2; b++) CHECK_ABS(M[a * 2 + b], a == b ? 1.0 : 0.0, 5e-3);
  /* the matrix is symmetric for any point set: r_ji (x) (-F r_ji) */
  CHECK_ABS(M[1], M[2], 1e-15);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_normalisation_2d),
      cmocka_unit_test(test_normalisation_3d),
      cmocka_unit_test(test_values),
      cmocka_unit_test(test_gradient_fd),
      cmocka_unit_test(test_compact_support),
      cmocka_unit_test(test_support_is_3dx),
      cmocka_unit_test(test_lattice_partition_of_unity),
      cmocka_unit_test(test_lattice_gradient_identity),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
