/* Viscous acceleration, PHYSICS.md "Viscous step" and docs/OPERATORS.md: a_v,i = sum_j mu_ij K_ij (u_j - u_i)
   with the pair coefficient of viscous_pair.h. A wall particle shows its prescribed velocity U_j (at rest or
   moving), or Morris's extrapolation of the fluid velocity relative to it, u_j - u_i = -beta (u_i - U_j)
   (HbsphWallBeta); its viscosity comes from the fluid next to it, not from its own one-sided shear rate
   (HbsphPairViscosity). The operator options of issue 14 (OptionsLoop):
     a_v,i = sum_j c_ij (u_j - u_i)  [ - mu_i G_i s1_i for -visc_operator consistent ],
   c_ij = K_ij w_ij mu_ij of viscous_terms.h (the pair weight of -visc_operator, the pair viscosity of
   -shear_rate), the wall velocity of -wall_velocity (operators.h). */
#include <hbsph/viscous_terms.h>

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

/* The operator options (any but the paper's): the pair term of HbsphViscousPair, shared with the Picard matrix;
   with rc and rgq its c_ij and K_ij w_ij (d mu/d gd)_ij recorded per pair (the exact Jacobian's assembly at
   this point reads them, viscous_jacobian.c). */
HBSPH_INLINE void OptionsLoop(const PetscInt d, HbsphSim sim, const PetscReal *u, PetscReal *av, PetscReal *rc, PetscReal *rgq)
{
  HbsphParticles *P          = sim->P;
  const PetscBool consistent = (PetscBool)(sim->visc_op == HBSPH_VISC_OP_CONSISTENT);

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal a[HBSPH_MAX_DIM] = {0, 0, 0};
    for (PetscInt q = sim->N->offset[i]; q < sim->N->act[i]; q++) { /* the pairs within the support */
      HbsphViscousPairTerm t;
      HbsphViscousPair(d, sim, i, q, u, &t);
      for (PetscInt k = 0; k < d; k++) a[k] += t.c * t.du[k];
      if (rc) {
        rc[q]  = t.c;
        rgq[q] = t.kw * t.dmu;
      }
    }
    if (consistent) {
      const PetscReal *G = &P->G[i * d * d], *s = &P->s1[i * d];
      for (PetscInt k = 0; k < d; k++)
        for (PetscInt b = 0; b < d; b++) a[k] -= P->mu[i] * G[k * d + b] * s[b];
    }
    for (PetscInt k = 0; k < d; k++) av[i * d + k] = a[k];
  }
}

PetscErrorCode HbsphComputeViscousAcceleration(HbsphSim sim, const PetscReal *u, PetscReal *av)
{
  PetscFunctionBeginUser;
  PetscCall(HbsphComputeViscousAccelerationRecord(sim, u, av, NULL, NULL));
  PetscFunctionReturn(0);
}

/* ... recording the operator options' pair terms into c and gq (per pair of the fluid rows within the
   support; NULL: none) */
PetscErrorCode HbsphComputeViscousAccelerationRecord(HbsphSim sim, const PetscReal *u, PetscReal *av, PetscReal *c, PetscReal *gq)
{
  const PetscBool options = (PetscBool)(sim->shear_rate != HBSPH_SHEAR_RATE_PARTICLE || sim->visc_op != HBSPH_VISC_OP_MORRIS || sim->wall_vel == HBSPH_WALL_VEL_QUADRATIC);

  PetscFunctionBeginUser;
  PetscCheck(options || !c, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Only the operator options' pair terms are recorded");
  if (options) HBSPH_DIM_DISPATCH(sim->P->dim, OptionsLoop, sim, u, av, c, gq);
  else if (sim->wall_vel == HBSPH_WALL_VEL_MORRIS) HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_TRUE, sim, u, av);
  else HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_FALSE, sim, u, av);
  PetscFunctionReturn(0);
}
