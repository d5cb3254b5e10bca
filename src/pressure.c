/* Pressure acceleration, PHYSICS.md "Pressure step": a_p,i = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij,
   over fluid and wall neighbours, plus the body force; stored in P->acc for owned fluid particles. */
#include <hbsph/hbsph.h>

/* Over each row's pairs within the support, row data and arrays in restrict locals (see continuity.c). */
HBSPH_INLINE void PressureLoop(const PetscInt d, HbsphSim sim)
{
  const HbsphParticles *P = sim->P;
  const PetscReal *restrict x = P->x, *restrict mass = P->mass, *restrict prho2 = P->prho2, *restrict F = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  PetscReal *restrict acc = P->acc;
  const PetscInt      nf  = P->n_fluid;
  const PetscBool     pressure = sim->terms.pressure, body = sim->terms.body_force;

  for (PetscInt i = 0; i < nf; i++) {
    PetscReal a[HBSPH_MAX_DIM] = {0, 0, 0}, xi[HBSPH_MAX_DIM];
    for (PetscInt k = 0; k < d; k++) xi[k] = x[i * d + k];
    if (pressure) {
      const PetscReal pi = prho2[i];
      for (PetscInt q = offset[i]; q < act[i]; q++) {
        const PetscInt j = idx[q];
        PetscReal      rij[HBSPH_MAX_DIM];
        for (PetscInt k = 0; k < d; k++) rij[k] = xi[k] - x[j * d + k]; /* F(r) is cached per pair */
        const PetscReal s = -mass[j] * (pi + prho2[j]) * F[q];
        for (PetscInt k = 0; k < d; k++) a[k] += s * rij[k];
      }
    }
    if (body)
      for (PetscInt k = 0; k < d; k++) a[k] += sim->body[k];
    for (PetscInt k = 0; k < d; k++) acc[i * d + k] = a[k];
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
