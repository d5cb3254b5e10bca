/* Shear rate from a velocity gradient, PHYSICS.md "Rheology": gd = sqrt(2 D:D), D = (G + G^T)/2, with
   G[a][b] = d u_a / d x_b stored row-major in a dim x dim array. Simple shear u_x = g y gives gd = |g|. */
#pragma once
#include <petscsys.h>

static inline PetscReal HbsphShearRate(PetscInt dim, const PetscReal *G)
{
  PetscReal dd = 0.0;
  for (PetscInt a = 0; a < dim; a++)
    for (PetscInt b = 0; b < dim; b++) {
      const PetscReal D = 0.5 * (G[a * dim + b] + G[b * dim + a]);
      dd += D * D;
    }
  return PetscSqrtReal(2.0 * dd);
}

/* d gd / d G[a][b] = 2 D_ab / gd (zero at gd = 0, where gd is not differentiable). */
static inline void HbsphShearRateDerivative(PetscInt dim, const PetscReal *G, PetscReal *dgd_dG)
{
  const PetscReal gd = HbsphShearRate(dim, G);
  for (PetscInt a = 0; a < dim; a++)
    for (PetscInt b = 0; b < dim; b++) dgd_dG[a * dim + b] = gd > 0.0 ? (G[a * dim + b] + G[b * dim + a]) / gd : 0.0;
}

/* The change of gd along dG, (d gd / d G) : dG = 2 D:dG / gd (zero at gd = 0): the exact Jacobian's product
   (viscous_jacobian.c), with one division where HbsphShearRateDerivative takes dim^2. */
static inline PetscReal HbsphShearRateChange(PetscInt dim, const PetscReal *G, const PetscReal *dG)
{
  PetscReal dd = 0.0, s = 0.0;
  for (PetscInt a = 0; a < dim; a++)
    for (PetscInt b = 0; b < dim; b++) {
      const PetscReal D = 0.5 * (G[a * dim + b] + G[b * dim + a]);
      dd += D * D;
      s += D * dG[a * dim + b];
    }
  return dd > 0.0 ? 2.0 * s / PetscSqrtReal(2.0 * dd) : 0.0;
}
