/* Shear rate from a velocity gradient, PHYSICS.md "Rheology": gd = sqrt(2 D:D), D = (G + G^T)/2, with
   G[a][b] = d u_a / d x_b stored row-major in a dim x dim array (-shear_rate_norm strain, the default).
   -shear_rate_norm gradient: gd = sqrt(G:G), the norm of the whole gradient, rotation W = (G - G^T)/2
   included (G:G = D:D + W:W). It is the norm that the Laplacian-form viscous operators, div(mu grad u),
   dissipate (docs/OPERATORS.md "Known limitation"): with it the viscosity is a function of what the operator
   penalises. In the continuum, div(mu(|G|) grad u) is then the derivative of one convex dissipation, whose
   Kacanov (Picard) iteration descends; the particle operators are not exactly such a derivative (pair
   viscosities, normalised weights, wall extrapolation), but measured, Picard's ||F|| then falls where with
   the strain norm it grew (docs/RESULTS.md "The Bingham cavity with the gradient norm").
   Both give gd = |g| in simple shear u_x = g y; in rigid rotation strain gives 0 and gradient sqrt(2)|w|, in
   planar extension diag(e, -e) 2|e| and sqrt(2)|e|. */
#pragma once
#include <petscsys.h>

typedef enum { HBSPH_SHEAR_NORM_STRAIN, HBSPH_SHEAR_NORM_GRADIENT } HbsphShearNorm;

static inline PetscReal HbsphShearRate(HbsphShearNorm norm, PetscInt dim, const PetscReal *G)
{
  PetscReal dd = 0.0;
  if (norm == HBSPH_SHEAR_NORM_GRADIENT) {
    for (PetscInt k = 0; k < dim * dim; k++) dd += G[k] * G[k];
    return PetscSqrtReal(dd);
  }
  for (PetscInt a = 0; a < dim; a++)
    for (PetscInt b = 0; b < dim; b++) {
      const PetscReal D = 0.5 * (G[a * dim + b] + G[b * dim + a]);
      dd += D * D;
    }
  return PetscSqrtReal(2.0 * dd);
}

/* d gd / d G[a][b] = 2 D_ab / gd, with -shear_rate_norm gradient G_ab / gd (zero at gd = 0, where gd is not
   differentiable). */
static inline void HbsphShearRateDerivative(HbsphShearNorm norm, PetscInt dim, const PetscReal *G, PetscReal *dgd_dG)
{
  const PetscReal gd = HbsphShearRate(norm, dim, G);
  for (PetscInt a = 0; a < dim; a++)
    for (PetscInt b = 0; b < dim; b++) {
      const PetscReal s = norm == HBSPH_SHEAR_NORM_GRADIENT ? G[a * dim + b] : G[a * dim + b] + G[b * dim + a];
      dgd_dG[a * dim + b] = gd > 0.0 ? s / gd : 0.0;
    }
}

/* The change of gd along dG, (d gd / d G) : dG = 2 D:dG / gd, with -shear_rate_norm gradient G:dG / gd (zero
   at gd = 0): the exact Jacobian's product
   (viscous_jacobian.c), with one division where HbsphShearRateDerivative takes dim^2. */
static inline PetscReal HbsphShearRateChange(HbsphShearNorm norm, PetscInt dim, const PetscReal *G, const PetscReal *dG)
{
  PetscReal dd = 0.0, s = 0.0;
  if (norm == HBSPH_SHEAR_NORM_GRADIENT) { /* G:dG / gd */
    for (PetscInt k = 0; k < dim * dim; k++) {
      dd += G[k] * G[k];
      s += G[k] * dG[k];
    }
    return dd > 0.0 ? s / PetscSqrtReal(dd) : 0.0;
  }
  for (PetscInt a = 0; a < dim; a++)
    for (PetscInt b = 0; b < dim; b++) {
      const PetscReal D = 0.5 * (G[a * dim + b] + G[b * dim + a]);
      dd += D * D;
      s += D * dG[a * dim + b];
    }
  return dd > 0.0 ? 2.0 * s / PetscSqrtReal(2.0 * dd) : 0.0;
}
