/* Pressure acceleration, PHYSICS.md "Pressure step": a_p,i = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij,
   over fluid and wall neighbours, plus the body force; stored in P->acc for owned fluid particles. */
#include <hbsph/hbsph.h>

HBSPH_INLINE void PressureLoop(const PetscInt d, HbsphSim sim)
{
  HbsphParticles *P = sim->P;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal a[HBSPH_MAX_DIM] = {0, 0, 0};
    if (sim->terms.pressure) {
      const PetscReal pi = P->prho2[i];
      for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
        const PetscInt j = sim->N->idx[q];
        PetscReal      rij[HBSPH_MAX_DIM];
        (void)HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij); /* F(r) is cached per pair */
        const PetscReal F = sim->N->F[q];
        const PetscReal s = -P->mass[j] * (pi + P->prho2[j]) * F;
        for (PetscInt k = 0; k < d; k++) a[k] += s * rij[k];
      }
    }
    if (sim->terms.body_force)
      for (PetscInt k = 0; k < d; k++) a[k] += sim->body[k];
    for (PetscInt k = 0; k < d; k++) P->acc[i * d + k] = a[k];
  }
}

PetscErrorCode HbsphComputePressureAcceleration(HbsphSim sim)
{
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_PRESSURE, 0, 0, 0, 0));
  HBSPH_DIM_DISPATCH(sim->P->dim, PressureLoop, sim);
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_PRESSURE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
