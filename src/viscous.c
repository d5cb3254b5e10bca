/* Viscous acceleration, PHYSICS.md "Viscous step": a_v,i = sum_j mu_ij K_ij (u_j - u_i) with the pair
   coefficient of viscous_pair.h. A wall particle shows its prescribed velocity U_j (at rest or moving), or
   Morris's extrapolation of the fluid velocity relative to it, u_j - u_i = -beta (u_i - U_j)
   (HbsphWallBeta); its viscosity comes from the fluid next to it, not from its own one-sided shear rate
   (HbsphPairViscosity). */
#include <hbsph/hbsph.h>

/* Over each row's pairs within the support, without per-pair branches: a_i += (c w_j) (u_j - u_i) with
   w_j = 1 for a fluid neighbour and beta for a wall (1 at rest or moving; HbsphWallBeta with -wall_velocity
   morris), which is bitwise c (u_j - u_i) and -(c beta) (u_i - U_j); the pair viscosity is selected, not
   branched on. */
HBSPH_INLINE void ViscousLoop(const PetscInt d, const PetscBool morris, HbsphSim sim, const PetscReal *u_, PetscReal *av)
{
  const HbsphParticles *P = sim->P;
  const PetscReal *restrict x = P->x, *restrict u = u_, *restrict mass = P->mass, *restrict rho = P->rho, *restrict mu = P->mu, *restrict kind = P->kind, *restrict F = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  const PetscInt            nf   = P->n_fluid;
  const PetscReal           eta2 = sim->eta2;
  const HbsphViscosityMean  mean = sim->visc_mean;
  const PetscBool           wall_pair = (PetscBool)(sim->wall_visc == HBSPH_WALL_VISC_PAIR);

  for (PetscInt i = 0; i < nf; i++) {
    PetscReal       a[HBSPH_MAX_DIM] = {0, 0, 0}, xi[HBSPH_MAX_DIM], ui[HBSPH_MAX_DIM];
    const PetscReal rhoi = rho[i], mui = mu[i];
    for (PetscInt k = 0; k < d; k++) {
      xi[k] = x[i * d + k];
      ui[k] = u[i * d + k];
    }
    for (PetscInt q = offset[i]; q < act[i]; q++) {
      const PetscInt j = idx[q];
      PetscReal      rij[HBSPH_MAX_DIM], r2 = 0.0;
      for (PetscInt k = 0; k < d; k++) {
        rij[k] = xi[k] - x[j * d + k];
        r2 += rij[k] * rij[k];
      }
      const PetscBool fluid   = (PetscBool)(kind[j] == (PetscReal)HBSPH_KIND_FLUID);
      const PetscReal mean_ij = HbsphViscosityPairMean(mean, mui, mu[j]);
      const PetscReal muij    = (!fluid && wall_pair) ? mui : mean_ij; /* HbsphPairViscosity */
      const PetscReal c       = muij * HbsphViscousK(mass[j], rhoi, rho[j], F[q], r2, eta2);
      const PetscReal wj      = (fluid || !morris) ? 1.0 : HbsphWallBeta(sim, i, j);
      const PetscReal cw      = c * wj; /* a wall: u_j - u_i = -beta (u_i - U_j) */
      for (PetscInt k = 0; k < d; k++) a[k] += cw * (u[j * d + k] - ui[k]);
    }
    for (PetscInt k = 0; k < d; k++) av[i * d + k] = a[k];
  }
}

PetscErrorCode HbsphComputeViscousAcceleration(HbsphSim sim, const PetscReal *u, PetscReal *av)
{
  PetscFunctionBeginUser;
  if (sim->wall_vel == HBSPH_WALL_VEL_MORRIS) HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_TRUE, sim, u, av);
  else HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_FALSE, sim, u, av);
  PetscFunctionReturn(0);
}
