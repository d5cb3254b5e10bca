/* Unit tests of the operator options' pure functions, include/hbsph/operators.h, against closed forms:
   linear and quadratic velocity fields on a lattice patch and on a perturbed one (particles displaced by up
   to 0.25 dx), in the interior and next to a plane wall (wall particles on the lattice rows y = 0, -dx, -2dx).
   The sums over neighbours are written out here, independently of the loops in src/. */
#include "hbsph_check.h"
#include <hbsph/kernel.h>
#include <hbsph/viscous_pair.h>
#include <hbsph/operators.h>

#define MAXP 2048

typedef struct {
  PetscInt  d, n, nw;           /* particles [0, n): fluid [0, n - nw), wall [n - nw, n) */
  PetscReal dx, h, x[MAXP * 3]; /* positions */
  PetscBool wall[MAXP];
} Patch;

/* Deterministic displacement in [-1, 1). */
static double Jitter(unsigned k)
{
  unsigned long long z = (unsigned long long)k * 0x9E3779B97F4A7C15ULL + 0x632BE59BD9B4E019ULL;
  z                    = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z                    = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return 2.0 * (double)(z >> 11) / 9007199254740992.0 - 1.0;
}

/* A lattice block |ix|, |iz| <= 5 and iy in [ylo, 6]; rows iy <= 0 are wall particles when walls is set
   (the wall surface y = 0); fluid particles are displaced by eps dx; particle 0 is the one under test, at
   (0, y0 dx, 0) before its displacement. */
static void MakePatch(Patch *p, PetscInt d, PetscReal eps, PetscBool walls, PetscInt y0)
{
  const PetscInt ylo = walls ? -2 : -5, zr = d == 3 ? 4 : 0;
  p->d = d, p->dx = 0.1, p->h = 1.5 * p->dx, p->n = 0, p->nw = 0;
  /* the particle under test first, the other fluid, then the walls */
  for (int pass = 0; pass < 3; pass++)
    for (PetscInt iz = -zr; iz <= zr; iz++)
      for (PetscInt iy = ylo; iy <= 6; iy++)
        for (PetscInt ix = -5; ix <= 5; ix++) {
          const PetscBool w = (PetscBool)(walls && iy <= 0), first = (PetscBool)(ix == 0 && iy == y0 && iz == 0);
          if ((pass == 0) != first || (pass == 2) != w) continue;
          PetscReal *x = &p->x[p->n * d];
          x[0] = ix * p->dx, x[1] = iy * p->dx;
          if (d == 3) x[2] = iz * p->dx;
          if (!w)
            for (PetscInt k = 0; k < d; k++) x[k] += eps * p->dx * Jitter((unsigned)(7 * p->n + k));
          if (walls && !w && x[1] <= 0.05 * p->dx) x[1] = 0.05 * p->dx + 0.5 * eps * p->dx; /* stay inside */
          p->wall[p->n] = w;
          p->n++;
          p->nw += w;
        }
}

/* A quadratic field (per component a): u_a = c_a + g_a . x + x^T H_a x / 2, symmetric H_a. */
typedef struct {
  PetscReal c[3], g[3][3], H[3][3][3];
} Quad;

static void QuadEval(const Quad *f, PetscInt d, const PetscReal *x, PetscReal *u, PetscReal *G)
{
  for (PetscInt a = 0; a < d; a++) {
    u[a] = f->c[a];
    for (PetscInt b = 0; b < d; b++) {
      u[a] += f->g[a][b] * x[b];
      PetscReal s = f->g[a][b];
      for (PetscInt c = 0; c < d; c++) {
        u[a] += 0.5 * f->H[a][b][c] * x[b] * x[c];
        s += f->H[a][b][c] * x[c];
      }
      if (G) G[a * d + b] = s;
    }
  }
}

/* A generic quadratic field; with noslip, one that equals c on the plane y = 0: u_a = c_a + y (g_a . x) with
   g_a . x linear (so u_a = c_a + y (p_a + q_a x + r_a y + s_a z)). */
static void QuadMake(Quad *f, PetscInt d, PetscBool noslip)
{
  unsigned k = 100;
  for (PetscInt a = 0; a < 3; a++) {
    f->c[a] = Jitter(k++);
    for (PetscInt b = 0; b < 3; b++) {
      f->g[a][b] = Jitter(k++);
      for (PetscInt c = 0; c < 3; c++) f->H[a][b][c] = 0.0;
    }
  }
  for (PetscInt a = 0; a < 3; a++)
    for (PetscInt b = 0; b < 3; b++)
      for (PetscInt c = b; c < 3; c++) f->H[a][b][c] = f->H[a][c][b] = 3.0 * Jitter(k++);
  if (noslip)
    for (PetscInt a = 0; a < 3; a++) {
      /* u_a = c_a + y (g_a1 + H_a10 x + H_a11 y / 2 ... ): zero the terms without a factor y */
      for (PetscInt b = 0; b < 3; b++) {
        if (b != 1) f->g[a][b] = 0.0;
        for (PetscInt c = 0; c < 3; c++)
          if (b != 1 && c != 1) f->H[a][b][c] = 0.0;
      }
    }
  (void)d;
}

/* The wall particle's prescribed velocity (U_w of the field on y = 0 at its x: c, since u = c there). */
static PetscReal Dist(const PetscReal *x)
{
  return PetscAbsReal(x[1]);
}

static const PetscReal NORMAL[3] = {0.0, 1.0, 0.0};

/* The gradient at particle 0 from the pure functions: S with the wall differences of `kind` (without the
   G v terms), R from the gradient matrix (corrected or not, quadratic walls folded in). */
static void Gradient(const Patch *p, const Quad *f, PetscBool corrected, HbsphWallVelocity kind, PetscReal beta_max, PetscReal *G)
{
  const PetscInt    d = p->d;
  const HbsphKernel k = HbsphKernelCreate(d, p->h);
  PetscReal         M[9] = {0}, S[9] = {0}, R[9], ui[3], uj[3];
  const PetscReal  *xi = &p->x[0];
  QuadEval(f, d, xi, ui, NULL);
  if (!corrected)
    for (PetscInt a = 0; a < d; a++) M[a * d + a] = 1.0;
  for (PetscInt j = 1; j < p->n; j++) {
    PetscReal rij[3], rji[3], e[3], du[3];
    const PetscReal r2 = HbsphPairSeparation(d, xi, &p->x[j * d], rij), F = HbsphKernelF(&k, PetscSqrtReal(r2)), V = PetscPowRealInt(p->dx, d);
    if (F == 0.0) continue;
    for (PetscInt a = 0; a < d; a++) rji[a] = -rij[a], e[a] = corrected ? rji[a] : 0.0;
    QuadEval(f, d, &p->x[j * d], uj, NULL);
    if (p->wall[j]) {
      const PetscReal beta = HbsphMorrisBeta(Dist(xi), Dist(&p->x[j * d]), beta_max);
      PetscReal       Uw[3];
      for (PetscInt a = 0; a < d; a++) Uw[a] = f->c[a];
      HbsphWallDifference(d, HbsphWallDiffFactor(kind, beta), ui, Uw, NULL, NULL, du);
      if (kind == HBSPH_WALL_VEL_QUADRATIC) {
        PetscReal v[3];
        HbsphQuadraticWallVector(d, beta, Dist(&p->x[j * d]), NORMAL, rji, v);
        for (PetscInt a = 0; a < d; a++) e[a] -= v[a];
      }
    } else
      for (PetscInt a = 0; a < d; a++) du[a] = uj[a] - ui[a];
    if (corrected || (p->wall[j] && kind == HBSPH_WALL_VEL_QUADRATIC)) HbsphGradientMatrixAdd(d, V, F, rij, e, M);
    HbsphGradientAdd(d, V, F, rij, du, S);
  }
  assert_true(HbsphInvertMatrix(d, M, R));
  HbsphGradientApply(d, S, R, G);
}

static double MaxDiff(PetscInt n, const PetscReal *a, const PetscReal *b)
{
  double m = 0.0;
  for (PetscInt k = 0; k < n; k++) m = fmax(m, fabs(a[k] - b[k]));
  return m;
}

static void test_invert(void **state)
{
  (void)state;
  /* M Minv = I to 1e-14 for well-conditioned 2x2 and 3x3 matrices; a singular one is refused. */
  for (PetscInt d = 2; d <= 3; d++) {
    PetscReal M[9], Minv[9];
    for (PetscInt k = 0; k < d * d; k++) M[k] = Jitter((unsigned)(31 * d + k)) + (k % (d + 1) == 0 ? 3.0 : 0.0);
    assert_true(HbsphInvertMatrix(d, M, Minv));
    for (PetscInt a = 0; a < d; a++)
      for (PetscInt b = 0; b < d; b++) {
        PetscReal s = 0.0;
        for (PetscInt c = 0; c < d; c++) s += M[a * d + c] * Minv[c * d + b];
        CHECK_ABS(s, a == b ? 1.0 : 0.0, 1e-14);
      }
    for (PetscInt k = 0; k < d * d; k++) M[k] = 1.0;
    assert_false(HbsphInvertMatrix(d, M, Minv));
  }
}

static void test_corrected_gradient(void **state)
{
  (void)state;
  /* The corrected gradient reproduces linear fields on perturbed particles (2D and 3D) and quadratic
     ones on the lattice, to round-off (1e-11 of |grad u| ~ 1: sums of ~30-100 terms of size 1/dx); the SPH
     gradient misses a linear field on the lattice by the lattice sum of the kernel's second moment
     (0.99727 in 2D: an error above 1e-3). */
  for (PetscInt d = 2; d <= 3; d++) {
    Patch p;
    Quad  f;
    PetscReal G[9], Gex[9], u[3];
    QuadMake(&f, d, PETSC_FALSE);
    for (PetscInt a = 0; a < 3; a++)
      for (PetscInt b = 0; b < 3; b++)
        for (PetscInt c = 0; c < 3; c++) f.H[a][b][c] = 0.0;
    MakePatch(&p, d, 0.25, PETSC_FALSE, 0);
    QuadEval(&f, d, &p.x[0], u, Gex);
    Gradient(&p, &f, PETSC_TRUE, HBSPH_WALL_VEL_ZERO, 2.0, G);
    assert_true(MaxDiff(d * d, G, Gex) < 1e-11);
    QuadMake(&f, d, PETSC_FALSE);
    MakePatch(&p, d, 0.0, PETSC_FALSE, 0);
    QuadEval(&f, d, &p.x[0], u, Gex);
    Gradient(&p, &f, PETSC_TRUE, HBSPH_WALL_VEL_ZERO, 2.0, G);
    assert_true(MaxDiff(d * d, G, Gex) < 1e-11);
    if (d == 2) {
      Gradient(&p, &f, PETSC_FALSE, HBSPH_WALL_VEL_ZERO, 2.0, G);
      assert_true(MaxDiff(d * d, G, Gex) > 1e-3);
    }
  }
}

static void test_quadratic_wall_gradient(void **state)
{
  (void)state;
  /* Next to a wall, with the quadratic wall folded into R: the gradient of a no-slip quadratic field is
     exact on the lattice (first and second fluid rows; 1e-11), and of a no-slip linear field on the perturbed
     patch (1e-11); walls at rest miss it by O(1) (the first row sees a zero velocity where the field is
     negative: error above 1e-2, measured 0.038). beta_max 10: beta = 1 + d_j/d_i is never capped here. */
  for (PetscInt d = 2; d <= 3; d++)
    for (PetscInt row = 1; row <= 2; row++) {
      Patch p;
      Quad  f;
      PetscReal G[9], Gex[9], u[3];
      QuadMake(&f, d, PETSC_TRUE);
      MakePatch(&p, d, 0.0, PETSC_TRUE, row);
      QuadEval(&f, d, &p.x[0], u, Gex);
      Gradient(&p, &f, PETSC_TRUE, HBSPH_WALL_VEL_QUADRATIC, 10.0, G);
      assert_true(MaxDiff(d * d, G, Gex) < 1e-11);
      Gradient(&p, &f, PETSC_TRUE, HBSPH_WALL_VEL_ZERO, 10.0, G);
      if (row == 1) assert_true(MaxDiff(d * d, G, Gex) > 1e-2);
      for (PetscInt a = 0; a < 3; a++)
        for (PetscInt b = 0; b < 3; b++)
          for (PetscInt c = 0; c < 3; c++) f.H[a][b][c] = 0.0;
      MakePatch(&p, d, 0.25, PETSC_TRUE, row);
      QuadEval(&f, d, &p.x[0], u, Gex);
      Gradient(&p, &f, PETSC_TRUE, HBSPH_WALL_VEL_QUADRATIC, 10.0, G);
      assert_true(MaxDiff(d * d, G, Gex) < 1e-11);
    }
}

static void test_wall_difference(void **state)
{
  (void)state;
  /* The quadratic wall's u_j - u_i = -beta^2 (u_i - U_w) + G_i v equals the no-slip quadratic field's
     difference for every fluid particle i within reach of the wall and every wall particle j, on the
     perturbed patch, given the exact G_i (1e-13 of |u| ~ 1); Morris' -beta (u_i - U_w) is exact for a
     linear field only (its error on the quadratic is above 1e-3). */
  for (PetscInt d = 2; d <= 3; d++) {
    Patch p;
    Quad  f;
    double worst = 0.0, worst_morris = 0.0;
    QuadMake(&f, d, PETSC_TRUE);
    MakePatch(&p, d, 0.25, PETSC_TRUE, 1);
    for (PetscInt i = 0; i < p.n - p.nw; i++)
      for (PetscInt j = p.n - p.nw; j < p.n; j++) {
        PetscReal rij[3], rji[3], ui[3], uj[3], Gi[9], v[3], du[3], dm[3];
        const PetscReal r2 = HbsphPairSeparation(d, &p.x[i * d], &p.x[j * d], rij);
        if (r2 >= 4.0 * p.h * p.h) continue;
        for (PetscInt a = 0; a < d; a++) rji[a] = -rij[a];
        QuadEval(&f, d, &p.x[i * d], ui, Gi);
        QuadEval(&f, d, &p.x[j * d], uj, NULL);
        const PetscReal beta = HbsphMorrisBeta(Dist(&p.x[i * d]), Dist(&p.x[j * d]), 100.0);
        HbsphQuadraticWallVector(d, beta, Dist(&p.x[j * d]), NORMAL, rji, v);
        HbsphWallDifference(d, HbsphWallDiffFactor(HBSPH_WALL_VEL_QUADRATIC, beta), ui, f.c, Gi, v, du);
        HbsphWallDifference(d, HbsphWallDiffFactor(HBSPH_WALL_VEL_MORRIS, beta), ui, f.c, NULL, NULL, dm);
        for (PetscInt a = 0; a < d; a++) {
          worst        = fmax(worst, fabs(du[a] - (uj[a] - ui[a])));
          worst_morris = fmax(worst_morris, fabs(dm[a] - (uj[a] - ui[a])));
        }
      }
    assert_true(worst < 1e-13);
    assert_true(worst_morris > 1e-3);
  }
  /* the factors: 1, beta, beta^2 */
  CHECK_ABS(HbsphWallDiffFactor(HBSPH_WALL_VEL_ZERO, 1.7), 1.0, 0.0);
  CHECK_ABS(HbsphWallDiffFactor(HBSPH_WALL_VEL_MORRIS, 1.7), 1.7, 0.0);
  CHECK_ABS(HbsphWallDiffFactor(HBSPH_WALL_VEL_QUADRATIC, 1.5), 2.25, 0.0);
}

/* sum_j K w_ij du_ij (times 1/n_i or A_i : e e) at particle 0 for a quadratic field, with the exact gradient
   in the consistent correction; mu linear (mu_ij its midpoint value, mu_i at particle 0) or 1. */
static void Operator(const Patch *p, const Quad *f, HbsphViscOperator op, HbsphWallVelocity kind, PetscBool varmu, PetscReal *a)
{
  const PetscInt    d = p->d, ns = HbsphSymSize(d);
  const HbsphKernel k = HbsphKernelCreate(d, p->h);
  const PetscReal   V = PetscPowRealInt(p->dx, d), eta2 = PetscSqr(0.01 * p->h), gmu[3] = {0.4, -0.3, 0.2};
  PetscReal         ui[3], Gi[9], nl = 0.0, Mc[HBSPH_SYM_MAX * HBSPH_SYM_MAX] = {0}, A[HBSPH_SYM_MAX], s1[3] = {0, 0, 0};
  const PetscReal  *xi = &p->x[0];
  QuadEval(f, d, xi, ui, Gi);
  for (int pass = 0; pass < 2; pass++) {
    for (PetscInt c = 0; c < d; c++) a[c] = 0.0;
    for (PetscInt j = 1; j < p->n; j++) {
      PetscReal rij[3], rji[3], uj[3], du[3];
      const PetscReal r2 = HbsphPairSeparation(d, xi, &p->x[j * d], rij), F = HbsphKernelF(&k, PetscSqrtReal(r2));
      if (F == 0.0) continue;
      const PetscReal K = HbsphViscousK(V, 1.0, 1.0, F, r2, eta2);
      for (PetscInt c = 0; c < d; c++) rji[c] = -rij[c];
      if (pass == 0) {
        nl += HbsphLaplacianMoment(d, K, r2);
        HbsphConsistentMatrixAdd(d, K, rij, r2, Mc);
        continue;
      }
      QuadEval(f, d, &p->x[j * d], uj, NULL);
      if (p->wall[j]) {
        const PetscReal beta = HbsphMorrisBeta(Dist(xi), Dist(&p->x[j * d]), 10.0);
        PetscReal       v[3];
        HbsphQuadraticWallVector(d, beta, Dist(&p->x[j * d]), NORMAL, rji, v);
        HbsphWallDifference(d, HbsphWallDiffFactor(kind, beta), ui, f->c, Gi, kind == HBSPH_WALL_VEL_QUADRATIC ? v : NULL, du);
      } else
        for (PetscInt c = 0; c < d; c++) du[c] = uj[c] - ui[c];
      const PetscReal w  = op == HBSPH_VISC_OP_MORRIS ? 1.0 : (op == HBSPH_VISC_OP_NORMALISED ? HbsphNormalisedWeight(nl, nl) : HbsphConsistentWeight(d, A, rij, r2));
      const PetscReal mq = varmu ? 1.0 + 0.5 * HbsphDot(d, gmu, rji) : 1.0;
      for (PetscInt c = 0; c < d; c++) a[c] += K * w * mq * du[c];
      if (op == HBSPH_VISC_OP_CONSISTENT)
        for (PetscInt b = 0; b < d; b++) s1[b] += K * w * rji[b];
    }
    if (pass == 0) assert_true(HbsphConsistentSolve(d, Mc, A));
  }
  (void)ns;
  if (op == HBSPH_VISC_OP_CONSISTENT)
    for (PetscInt c = 0; c < d; c++)
      for (PetscInt b = 0; b < d; b++) a[c] -= 1.0 * Gi[c * d + b] * s1[b];
}

/* Lap u_a = sum_b H_abb. */
static void Laplacian(const Quad *f, PetscInt d, PetscReal *lap)
{
  for (PetscInt a = 0; a < d; a++) {
    lap[a] = 0.0;
    for (PetscInt b = 0; b < d; b++) lap[a] += f->H[a][b][b];
  }
}

static void test_operators_quadratic(void **state)
{
  (void)state;
  /* Closed form Lap u_a = sum_b H_abb (constant for a quadratic field). Tolerances 1e-10 of |Lap u| ~ 5:
     sums of ~30-100 terms of size |u| K ~ 1/dx^2 = 100 with round-off 1e-16 each, and the 3x3 / 6x6 solve.
       lattice, interior:     normalised and consistent exact; Morris off by the lattice moment (1 - 0.99727 in
                              2D, 1 - 0.99948 in 3D, measured: above 2e-4 relative)
       lattice, next to wall: normalised and consistent with quadratic walls exact; with Morris walls not in the
                              first row (> 0.05, measured 0.13 against |Lap u| = 1.6)
       perturbed, interior and next to the wall: consistent exact (the exact gradient in its correction);
                              normalised not (the first moment of the disordered neighbours: > 0.1) */
  for (PetscInt d = 2; d <= 3; d++) {
    Patch     p;
    Quad      f;
    PetscReal a[3], lap[3];
    QuadMake(&f, d, PETSC_FALSE);
    Laplacian(&f, d, lap);
    MakePatch(&p, d, 0.0, PETSC_FALSE, 0);
    Operator(&p, &f, HBSPH_VISC_OP_NORMALISED, HBSPH_WALL_VEL_ZERO, PETSC_FALSE, a);
    assert_true(MaxDiff(d, a, lap) < 1e-10);
    Operator(&p, &f, HBSPH_VISC_OP_CONSISTENT, HBSPH_WALL_VEL_ZERO, PETSC_FALSE, a);
    assert_true(MaxDiff(d, a, lap) < 1e-10);
    Operator(&p, &f, HBSPH_VISC_OP_MORRIS, HBSPH_WALL_VEL_ZERO, PETSC_FALSE, a);
    assert_true(MaxDiff(d, a, lap) > 2e-4 * fmax(fabs(lap[0]), fabs(lap[1])));
    MakePatch(&p, d, 0.25, PETSC_FALSE, 0);
    Operator(&p, &f, HBSPH_VISC_OP_CONSISTENT, HBSPH_WALL_VEL_ZERO, PETSC_FALSE, a);
    assert_true(MaxDiff(d, a, lap) < 1e-10);
    Operator(&p, &f, HBSPH_VISC_OP_NORMALISED, HBSPH_WALL_VEL_ZERO, PETSC_FALSE, a);
    assert_true(MaxDiff(d, a, lap) > 0.1);

    QuadMake(&f, d, PETSC_TRUE);
    Laplacian(&f, d, lap);
    for (PetscInt row = 1; row <= 2; row++) {
      MakePatch(&p, d, 0.0, PETSC_TRUE, row);
      Operator(&p, &f, HBSPH_VISC_OP_NORMALISED, HBSPH_WALL_VEL_QUADRATIC, PETSC_FALSE, a);
      assert_true(MaxDiff(d, a, lap) < 1e-10);
      Operator(&p, &f, HBSPH_VISC_OP_CONSISTENT, HBSPH_WALL_VEL_QUADRATIC, PETSC_FALSE, a);
      assert_true(MaxDiff(d, a, lap) < 1e-10);
      Operator(&p, &f, HBSPH_VISC_OP_NORMALISED, HBSPH_WALL_VEL_MORRIS, PETSC_FALSE, a);
      if (row == 1) assert_true(MaxDiff(d, a, lap) > 0.05); /* the second row sees only the surface row (U_w) */
      MakePatch(&p, d, 0.25, PETSC_TRUE, row);
      Operator(&p, &f, HBSPH_VISC_OP_CONSISTENT, HBSPH_WALL_VEL_QUADRATIC, PETSC_FALSE, a);
      assert_true(MaxDiff(d, a, lap) < 1e-10);
    }
  }
}

static void test_operators_variable_viscosity(void **state)
{
  (void)state;
  /* div(mu grad u) = mu Lap u + (grad u) grad mu with mu = 1 + gmu . (x - x_i) and the pair viscosity its
     midpoint value: the normalised and consistent operators give it exactly on the lattice (1e-10 as
     above): the grad mu . grad u term comes from mu_ij, not from a separate term. */
  for (PetscInt d = 2; d <= 3; d++) {
    Patch           p;
    Quad            f;
    PetscReal       a[3], ref[3], ui[3], Gi[9];
    const PetscReal gmu[3] = {0.4, -0.3, 0.2};
    QuadMake(&f, d, PETSC_FALSE);
    MakePatch(&p, d, 0.0, PETSC_FALSE, 0);
    QuadEval(&f, d, &p.x[0], ui, Gi);
    for (PetscInt c = 0; c < d; c++) {
      ref[c] = 0.0;
      for (PetscInt b = 0; b < d; b++) ref[c] += f.H[c][b][b] + Gi[c * d + b] * gmu[b];
    }
    Operator(&p, &f, HBSPH_VISC_OP_NORMALISED, HBSPH_WALL_VEL_ZERO, PETSC_TRUE, a);
    assert_true(MaxDiff(d, a, ref) < 1e-10);
    Operator(&p, &f, HBSPH_VISC_OP_CONSISTENT, HBSPH_WALL_VEL_ZERO, PETSC_TRUE, a);
    assert_true(MaxDiff(d, a, ref) < 1e-10);
  }
}

static void test_consistent_weights(void **state)
{
  (void)state;
  /* A_i closes sum_j K (A : e e) r r / 2 = I on the perturbed patch (1e-12), and on the lattice A is
     isotropic (A_ab = delta_ab / (d n_i)... in the scalar form: A : e e = 1 / n_i for every pair, 1e-12). */
  for (PetscInt d = 2; d <= 3; d++)
    for (int pert = 0; pert < 2; pert++) {
      Patch             p;
      const HbsphKernel k  = HbsphKernelCreate(d, 0.15);
      const PetscInt    ns = HbsphSymSize(d);
      PetscReal         Mc[HBSPH_SYM_MAX * HBSPH_SYM_MAX] = {0}, A[HBSPH_SYM_MAX], C[9] = {0}, nl = 0.0;
      MakePatch(&p, d, pert ? 0.25 : 0.0, PETSC_FALSE, 0);
      for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) assert_true(HbsphConsistentSolve(d, Mc, A));
        for (PetscInt j = 1; j < p.n; j++) {
          PetscReal       rij[3];
          const PetscReal r2 = HbsphPairSeparation(d, &p.x[0], &p.x[j * d], rij), F = HbsphKernelF(&k, PetscSqrtReal(r2));
          if (F == 0.0) continue;
          const PetscReal K = HbsphViscousK(PetscPowRealInt(p.dx, d), 1.0, 1.0, F, r2, 0.0);
          if (pass == 0) {
            HbsphConsistentMatrixAdd(d, K, rij, r2, Mc);
            nl += HbsphLaplacianMoment(d, K, r2);
            continue;
          }
          const PetscReal w = HbsphConsistentWeight(d, A, rij, r2);
          for (PetscInt a = 0; a < d; a++)
            for (PetscInt b = 0; b < d; b++) C[a * d + b] += 0.5 * K * w * rij[a] * rij[b];
          if (!pert) CHECK_REL(w, 1.0 / nl, 1e-12);
        }
      }
      (void)ns;
      for (PetscInt a = 0; a < d; a++)
        for (PetscInt b = 0; b < d; b++) CHECK_ABS(C[a * d + b], a == b ? 1.0 : 0.0, 1e-12);
    }
}

static void test_pair_gradient(void **state)
{
  (void)state;
  /* For a quadratic field and exact particle gradients, the pair's midpoint gradient equals the field's
     gradient at the midpoint (the mean of two gradients of a linear gradient field and the secant of a
     quadratic are both exact there), for every pair of the perturbed patch (1e-12). For a wall pair of a
     no-slip field without mixed terms (u_a = c_a + y (p_a + r_a y)), the gradient of the quadratic
     extrapolation half-way is exact too; the Morris one only for linear fields. A linear field gives the
     same gradient on every pair, so a plug (G = 0) gives gd = 0 on every pair inside it. */
  for (PetscInt d = 2; d <= 3; d++) {
    Patch  p;
    Quad   f;
    double worst = 0.0, worstw = 0.0, worstm = 0.0;
    QuadMake(&f, d, PETSC_FALSE);
    MakePatch(&p, d, 0.25, PETSC_FALSE, 0);
    for (PetscInt i = 0; i < 40; i++)
      for (PetscInt j = 0; j < p.n; j++) {
        PetscReal rij[3], rji[3], xm[3], ui[3], uj[3], um[3], Gi[9], Gj[9], Gm[9], Gq[9], du[3];
        const PetscReal r2 = HbsphPairSeparation(d, &p.x[i * d], &p.x[j * d], rij);
        if (j == i || r2 >= 4.0 * p.h * p.h) continue;
        for (PetscInt c = 0; c < d; c++) rji[c] = -rij[c], xm[c] = p.x[i * d + c] - 0.5 * rij[c];
        QuadEval(&f, d, &p.x[i * d], ui, Gi);
        QuadEval(&f, d, &p.x[j * d], uj, Gj);
        QuadEval(&f, d, xm, um, Gm);
        for (PetscInt c = 0; c < d; c++) du[c] = uj[c] - ui[c];
        HbsphPairGradient(d, Gi, Gj, du, rji, r2, Gq);
        worst = fmax(worst, MaxDiff(d * d, Gq, Gm));
      }
    assert_true(worst < 1e-12);
    QuadMake(&f, d, PETSC_TRUE);
    for (PetscInt a = 0; a < 3; a++) /* no mixed terms: u_a = c_a + y (g_a1 + H_a11 y / 2) */
      for (PetscInt b = 0; b < 3; b++)
        for (PetscInt c = 0; c < 3; c++)
          if (b != 1 || c != 1) f.H[a][b][c] = 0.0;
    MakePatch(&p, d, 0.25, PETSC_TRUE, 1);
    for (int kind = 0; kind < 2; kind++)
      for (PetscInt i = 0; i < p.n - p.nw; i++)
        for (PetscInt j = p.n - p.nw; j < p.n; j++) {
          PetscReal rij[3], rji[3], xm[3], ui[3], uj[3], um[3], Gi[9], Gm[9], Gq[9], du[3], v[3];
          const PetscReal r2 = HbsphPairSeparation(d, &p.x[i * d], &p.x[j * d], rij);
          if (r2 >= 4.0 * p.h * p.h) continue;
          for (PetscInt c = 0; c < d; c++) rji[c] = -rij[c], xm[c] = p.x[i * d + c] - 0.5 * rij[c];
          QuadEval(&f, d, &p.x[i * d], ui, Gi);
          QuadEval(&f, d, &p.x[j * d], uj, NULL);
          QuadEval(&f, d, xm, um, Gm);
          const PetscReal di = Dist(&p.x[i * d]), dj = Dist(&p.x[j * d]), beta = HbsphMorrisBeta(di, dj, 100.0);
          const HbsphWallVelocity K = kind ? HBSPH_WALL_VEL_MORRIS : HBSPH_WALL_VEL_QUADRATIC;
          HbsphQuadraticWallVector(d, beta, dj, NORMAL, rji, v);
          HbsphWallDifference(d, HbsphWallDiffFactor(K, beta), ui, f.c, Gi, kind ? NULL : v, du);
          HbsphWallPairGradient(d, K, beta, di, dj, NORMAL, Gi, ui, f.c, du, rji, r2, Gq);
          if (kind) worstm = fmax(worstm, MaxDiff(d * d, Gq, Gm));
          else worstw = fmax(worstw, MaxDiff(d * d, Gq, Gm));
        }
    assert_true(worstw < 1e-12);
    assert_true(worstm > 1e-2);
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_invert),
    cmocka_unit_test(test_corrected_gradient),
    cmocka_unit_test(test_quadratic_wall_gradient),
    cmocka_unit_test(test_wall_difference),
    cmocka_unit_test(test_operators_quadratic),
    cmocka_unit_test(test_operators_variable_viscosity),
    cmocka_unit_test(test_consistent_weights),
    cmocka_unit_test(test_pair_gradient),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
