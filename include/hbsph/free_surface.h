/* Free-surface pieces shared by the detection (src/free_surface.c), delta-SPH (src/continuity.c), particle
   shifting (src/shifting.c) and the tests: pure functions of one particle's sums, free of MPI and PETSc
   objects.

   Detection (Marrone et al. 2010, Comput. Methods Appl. Mech. Eng. 199:1526; PHYSICS.md "Beyond the
   channel"): B_i = sum_j grad_i W_ij (x) r_ji V_j over all neighbours, fluid and wall (a wall fills the
   kernel support as the fluid does), is the identity inside the fluid and loses rank where the support is
   truncated; lambda_i, the smallest eigenvalue of its symmetric part, is about 1 inside, 0.50 on a flat
   surface of a lattice, 0.25 (2D) and 0.19 (3D) at a block's corner, 0.82-0.86 one row below a surface
   (Wendland C2 with support 3 dx: measured on lattices, tests/mpi/test_free_surface.c). Particles with
   lambda <= HBSPH_FS_LAMBDA_SURFACE are on the surface; those above HBSPH_FS_LAMBDA_INTERIOR inside; in
   between, on the surface if no neighbour lies in the scan region on the outer side of the normal
   n_i = -L_i sum_j grad_i W_ij V_j / |...| (HbsphFreeSurfaceInScan). Marrone's thresholds 0.2 and 0.75
   separate these lattice values with margins 0.05 or more. */
#pragma once
#include <petscsys.h>
#include <hbsph/eos.h>

#define HBSPH_FS_LAMBDA_SURFACE  0.2
#define HBSPH_FS_LAMBDA_INTERIOR 0.75
/* The floor of the renormalisation: L_i = (B_i + s I)^-1 with s = max(0, floor - lambda_i), so that
   |L_i| <= 1/floor where the support is nearly empty (a splash, a thin film, an isolated particle), and
   L_i = B_i^-1 (linear consistency) wherever lambda_i >= floor, which includes every particle of a flat
   surface or a wall (lambda about 0.5). The floor is the surface threshold: below it a particle is on the
   surface whatever its normal. */
#define HBSPH_FS_LAMBDA_FLOOR 0.2

/* Particle classes of P->fs. */
#define HBSPH_FS_INTERIOR 0.0
#define HBSPH_FS_VICINITY 1.0 /* a surface particle within the kernel support */
#define HBSPH_FS_SURFACE  2.0

/* The smallest eigenvalue of the symmetric part of the d x d matrix M (row-major). */
static inline PetscReal HbsphSymMinEigenvalue(PetscInt d, const PetscReal *M)
{
  if (d == 2) {
    const PetscReal a = M[0], b = 0.5 * (M[1] + M[2]), c = M[3];
    const PetscReal m = 0.5 * (a + c), r = PetscSqrtReal(0.25 * (a - c) * (a - c) + b * b);
    return m - r;
  }
  /* symmetric 3 x 3: the trigonometric solution (Smith 1961) */
  const PetscReal a00 = M[0], a11 = M[4], a22 = M[8];
  const PetscReal a01 = 0.5 * (M[1] + M[3]), a02 = 0.5 * (M[2] + M[6]), a12 = 0.5 * (M[5] + M[7]);
  const PetscReal p1 = a01 * a01 + a02 * a02 + a12 * a12;
  const PetscReal q  = (a00 + a11 + a22) / 3.0;
  if (p1 <= 1e-30 * (q * q + 1e-300)) return PetscMin(a00, PetscMin(a11, a22));
  const PetscReal p2 = (a00 - q) * (a00 - q) + (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + 2.0 * p1;
  const PetscReal p  = PetscSqrtReal(p2 / 6.0);
  const PetscReal b00 = (a00 - q) / p, b11 = (a11 - q) / p, b22 = (a22 - q) / p, b01 = a01 / p, b02 = a02 / p, b12 = a12 / p;
  const PetscReal detb = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02);
  const PetscReal r    = PetscMax(-1.0, PetscMin(1.0, 0.5 * detb));
  const PetscReal phi  = PetscAcosReal(r) / 3.0;
  return q + 2.0 * p * PetscCosReal(phi + 2.0 * PETSC_PI / 3.0); /* the smallest of the three */
}

/* Minv = (M + s I)^-1 with s = max(0, floor - lambda), lambda = HbsphSymMinEigenvalue(d, M) (returned).
   The symmetric part of M + s I is then >= floor, so M + s I is invertible and |Minv| <= 1/floor. */
static inline PetscReal HbsphRenormalisationInverse(PetscInt d, const PetscReal *M, PetscReal floor, PetscReal *Minv)
{
  const PetscReal lambda = HbsphSymMinEigenvalue(d, M), s = lambda < floor ? floor - lambda : 0.0;
  PetscReal       A[9];
  for (PetscInt k = 0; k < d * d; k++) A[k] = M[k];
  for (PetscInt k = 0; k < d; k++) A[k * d + k] += s;
  if (d == 2) {
    const PetscReal det = A[0] * A[3] - A[1] * A[2];
    Minv[0]             = A[3] / det;
    Minv[1]             = -A[1] / det;
    Minv[2]             = -A[2] / det;
    Minv[3]             = A[0] / det;
  } else {
    const PetscReal c00 = A[4] * A[8] - A[5] * A[7], c01 = A[5] * A[6] - A[3] * A[8], c02 = A[3] * A[7] - A[4] * A[6];
    const PetscReal det = A[0] * c00 + A[1] * c01 + A[2] * c02;
    Minv[0]             = c00 / det;
    Minv[1]             = (A[2] * A[7] - A[1] * A[8]) / det;
    Minv[2]             = (A[1] * A[5] - A[2] * A[4]) / det;
    Minv[3]             = c01 / det;
    Minv[4]             = (A[0] * A[8] - A[2] * A[6]) / det;
    Minv[5]             = (A[2] * A[3] - A[0] * A[5]) / det;
    Minv[6]             = c02 / det;
    Minv[7]             = (A[1] * A[6] - A[0] * A[7]) / det;
    Minv[8]             = (A[0] * A[4] - A[1] * A[3]) / det;
  }
  return lambda;
}

/* Marrone's scan region of particle i with outward unit normal n and scan radius hs (a third of the
   kernel support, Marrone's h): with y = x_ji - hs n (x_ji = x_j - x_i, y measured from the point
   T = x_i + hs n), a neighbour j lies in it if |x_ji| >= sqrt(2) hs and |y| < hs (the disc about T), or
   |x_ji| < sqrt(2) hs and |n . y| + |y - (n . y) n| < hs (the square about T turned by 45 degrees). A
   particle of the intermediate class with no neighbour in its scan region is on the free surface. */
static inline PetscBool HbsphFreeSurfaceInScan(PetscInt d, const PetscReal *n, const PetscReal *xji, PetscReal hs)
{
  PetscReal y[3], r2 = 0.0, y2 = 0.0, yn = 0.0;
  for (PetscInt k = 0; k < d; k++) {
    y[k] = xji[k] - hs * n[k];
    r2 += xji[k] * xji[k];
    y2 += y[k] * y[k];
    yn += y[k] * n[k];
  }
  if (r2 >= 2.0 * hs * hs) return (PetscBool)(y2 < hs * hs);
  const PetscReal t2 = PetscMax(y2 - yn * yn, 0.0);
  return (PetscBool)(PetscAbsReal(yn) + PetscSqrtReal(t2) < hs);
}

/* v <- v - (n . v) n: the component of v along the unit normal n removed (shifting at the surface). */
static inline void HbsphRemoveNormalComponent(PetscInt d, const PetscReal *n, PetscReal *v)
{
  PetscReal vn = 0.0;
  for (PetscInt k = 0; k < d; k++) vn += n[k] * v[k];
  for (PetscInt k = 0; k < d; k++) v[k] -= vn * n[k];
}

/* The density of fluid at rest at depth `depth` below a free surface under gravity g (PHYSICS.md
   "Hydrostatic start"): p = p_b + rho0 g depth, rho from the inverse Tait law. */
static inline PetscReal HbsphHydrostaticDensity(const HbsphEOS *e, PetscReal g, PetscReal depth)
{
  return HbsphEOSDensity(e, e->p_background + e->rho0 * g * depth);
}
