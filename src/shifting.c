/* Particle shifting, include/hbsph/shifting.h: the displacement of every owned fluid particle at the
   positions of the start of the step, over all its neighbours (walls included, so that the fluid keeps its
   spacing from the walls), capped at -shift_max dx. The time loop adds it to the advection. In scenes with
   a free surface its normal component is removed on the surface and in its vicinity (free_surface.c). */
#include <hbsph/hbsph.h>
#include <hbsph/shifting.h>
#include <hbsph/free_surface.h>

HBSPH_INLINE void ShiftLoop(const PetscInt d, HbsphSim sim, PetscReal C, PetscReal cap, const PetscBool free_surface)
{
  HbsphParticles *P       = sim->P;
  const PetscReal inv_Wdx = 1.0 / HbsphKernelW(&sim->kernel, sim->dx);

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal s[HBSPH_MAX_DIM] = {0, 0, 0}, n2 = 0.0;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->act[i]; q++) { /* the pairs within the support */
      const PetscInt j = sim->N->idx[q];
      PetscReal      rij[HBSPH_MAX_DIM];
      const PetscReal r2 = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
      const PetscReal F  = sim->N->F[q];
      if (F == 0.0) continue;
      const PetscReal c = HbsphShiftWeight(HbsphKernelW(&sim->kernel, PetscSqrtReal(r2)), inv_Wdx, sim->shift_R) * F * P->vol[j]; /* grad_i W_ij = F r_ij */
      for (PetscInt k = 0; k < d; k++) s[k] += c * rij[k];
    }
    for (PetscInt k = 0; k < d; k++) s[k] *= -C;
    /* delta+-SPH at a free surface (Sun et al. 2017): on it and within the kernel support of it, only
       the tangential part, so that shifting never carries particles out through the surface (the
       concentration gradient points out of it there, whatever the arrangement) */
    if (free_surface && P->fs[i] != HBSPH_FS_INTERIOR) HbsphRemoveNormalComponent(d, &P->fsn[i * d], s);
    for (PetscInt k = 0; k < d; k++) n2 += s[k] * s[k];
    const PetscReal scale = n2 > cap * cap ? cap / PetscSqrtReal(n2) : 1.0;
    for (PetscInt k = 0; k < d; k++) P->dr[i * d + k] = scale * s[k];
  }
}

PetscErrorCode HbsphComputeShift(HbsphSim sim)
{
  const PetscReal Ma = sim->umax / sim->eos.c0, C = sim->cfl * PetscMin(Ma, 1.0) * 4.0 * sim->h * sim->h;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_SHIFT, 0, 0, 0, 0));
  if (sim->terms.free_surface) HBSPH_DIM_DISPATCH(sim->P->dim, ShiftLoop, sim, C, sim->shift_max * sim->dx, PETSC_TRUE);
  else HBSPH_DIM_DISPATCH(sim->P->dim, ShiftLoop, sim, C, sim->shift_max * sim->dx, PETSC_FALSE);
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_SHIFT, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
