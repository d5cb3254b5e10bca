/* Unit tests of the pair pieces of the exact viscous Jacobian, include/hbsph/viscous_linear.h: the shear
   rate of particle p from the SPH velocity gradient G_p = sum_j (u_j - u_p) (x) g_pj, g_pj = V_j F(r) r_pj,
   and its derivative with respect to every velocity it reads, d gd_p / d u_j = (d gd / d G) g_pj and
   d gd_p / d u_p = -sum_j (d gd / d G) g_pj, against central differences of gd_p(u). */
#include "hbsph_check.h"
#include <hbsph/kernel.h>
#include <hbsph/shear.h>
#include <hbsph/viscous_linear.h>

/* Deterministic pseudo-random numbers in [-1, 1) (a 64-bit LCG; reproducible on every platform). */
static double lcg(uint64_t *s)
{
  *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
  return (double)(*s >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}

#define NNB 12

typedef struct {
  int    dim, n;
  double r[NNB][3], V[NNB], F[NNB];
} Neighbourhood;

/* gd_p for the velocities u (u[0]: particle p, u[1 + j]: neighbour j) */
static double ShearRateOf(HbsphShearNorm norm, const Neighbourhood *nb, const double u[][3])
{
  double G[9] = {0};
  for (int j = 0; j < nb->n; j++) {
    double g[3];
    HbsphVelocityGradientWeight(nb->dim, nb->V[j], nb->F[j], nb->r[j], g);
    for (int a = 0; a < nb->dim; a++)
      for (int b = 0; b < nb->dim; b++) G[a * nb->dim + b] += (u[1 + j][a] - u[0][a]) * g[b];
  }
  return HbsphShearRate(norm, nb->dim, G);
}

static void test_velocity_derivative_fd(void **state)
{
  (void)state;
  /* A particle with NNB neighbours at random separations within the Wendland support (h = 1), the kernel
     factor F(r) of kernel.h, random volumes and velocities (O(1), so gd = O(10) and far from D = 0). Step
     1e-6 on each velocity component: the truncation error is ~ h^2 |d^3 gd| = O(1e-12), round-off
     eps gd / 1e-6 ~ 1e-9; the derivatives are O(1-10): tolerance 1e-7 absolute. Ten neighbourhoods per
     dimension, with either norm of -shear_rate_norm. */
  uint64_t seed = 13u;
  for (int nm = 0; nm < 2; nm++) {
    for (int dim = 2; dim <= 3; dim++) {
      const HbsphShearNorm norm = nm ? HBSPH_SHEAR_NORM_GRADIENT : HBSPH_SHEAR_NORM_STRAIN;
      const HbsphKernel    k    = HbsphKernelCreate(dim, 1.0);
      for (int trial = 0; trial < 10; trial++) {
        Neighbourhood nb = {.dim = dim, .n = NNB};
        double        u[NNB + 1][3] = {{0}}, dgd_dG[9], G[9] = {0};
        for (int j = 0; j < NNB; j++) {
          double r2;
          do {
            r2 = 0.0;
            for (int a = 0; a < dim; a++) {
              nb.r[j][a] = 2.0 * lcg(&seed);
              r2 += nb.r[j][a] * nb.r[j][a];
            }
          } while (r2 >= 4.0 || r2 < 1e-2);
          nb.F[j] = HbsphKernelF(&k, sqrt(r2));
          nb.V[j] = 0.5 + 0.25 * lcg(&seed);
        }
        for (int j = 0; j <= NNB; j++)
          for (int a = 0; a < dim; a++) u[j][a] = lcg(&seed);
        /* the analytic derivatives of the header */
        for (int j = 0; j < NNB; j++) {
          double g[3];
          HbsphVelocityGradientWeight(dim, nb.V[j], nb.F[j], nb.r[j], g);
          for (int a = 0; a < dim; a++)
            for (int b = 0; b < dim; b++) G[a * dim + b] += (u[1 + j][a] - u[0][a]) * g[b];
        }
        HbsphShearRateDerivative(norm, dim, G, dgd_dG);
        double eself[3] = {0, 0, 0};
        for (int j = 0; j < NNB; j++) {
          double g[3], e[3];
          HbsphVelocityGradientWeight(dim, nb.V[j], nb.F[j], nb.r[j], g);
          HbsphShearRateVelocityDerivative(dim, dgd_dG, g, e);
          for (int a = 0; a < dim; a++) {
            const double h = 1e-6, u0 = u[1 + j][a];
            u[1 + j][a]     = u0 + h;
            const double fp = ShearRateOf(norm, &nb, (const double(*)[3])u);
            u[1 + j][a]     = u0 - h;
            const double fm = ShearRateOf(norm, &nb, (const double(*)[3])u);
            u[1 + j][a]     = u0;
            CHECK_ABS(e[a], (fp - fm) / (2.0 * h), 1e-7);
            eself[a] -= e[a];
          }
        }
        for (int a = 0; a < dim; a++) {
          const double h = 1e-6, u0 = u[0][a];
          u[0][a]         = u0 + h;
          const double fp = ShearRateOf(norm, &nb, (const double(*)[3])u);
          u[0][a]         = u0 - h;
          const double fm = ShearRateOf(norm, &nb, (const double(*)[3])u);
          u[0][a]         = u0;
          CHECK_ABS(eself[a], (fp - fm) / (2.0 * h), 1e-7);
        }
      }
    }
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_velocity_derivative_fd),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
