/* Pressure from the Tait EOS for fluid particles, and the wall pressure of Adami, Hu & Adams (2012):
     p_w = [ sum_f p_f W_wf + (b - a_w) . sum_f rho_f r_wf W_wf ] / sum_f W_wf,   r_wf = x_w - x_f,
   walls at rest (a_w = 0); a wall's density follows from its pressure through the inverse EOS so that
   the pressure force p/rho^2 is consistent. Walls with no fluid in reach keep p_background, rho0. With a
   free surface (no background pressure) neither the fluid's nor the wall's pressure is allowed below zero. */
#include <hbsph/hbsph.h>

PetscErrorCode HbsphComputePressure(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim, nloc = P->n_owned + P->n_ghost;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_EOS_WALL, 0, 0, 0, 0));
  for (PetscInt i = 0; i < nloc; i++)
    if (HbsphIsFluid(P, i)) P->p[i] = HbsphEOSPressure(&sim->eos, P->rho[i]);
  /* A free-surface flow carries no tension: the Tait pressure below rho0 would pull particles together
     (artificial surface tension, clumping at the surface) and into the walls where a surge thins. */
  if (sim->terms.free_surface)
    for (PetscInt i = 0; i < nloc; i++)
      if (HbsphIsFluid(P, i)) P->p[i] = PetscMax(P->p[i], 0.0);
  if (sim->terms.walls) {
    for (PetscInt w = P->n_fluid; w < P->n_owned; w++) {
      PetscReal sw = 0.0, sp = 0.0, srr[HBSPH_MAX_DIM] = {0, 0, 0};
      for (PetscInt q = sim->N->offset[w]; q < sim->N->act[w]; q++) { /* the pairs within the support */
        const PetscInt f = sim->N->idx[q];
        if (!HbsphIsFluid(P, f)) continue;
        PetscReal       rwf[HBSPH_MAX_DIM];
        const PetscReal r2 = HbsphPairSeparation(d, &P->x[w * d], &P->x[f * d], rwf);
        const PetscReal W = HbsphKernelW(&sim->kernel, PetscSqrtReal(r2));
        sw += W;
        sp += P->p[f] * W;
        for (PetscInt k = 0; k < d; k++) srr[k] += P->rho[f] * rwf[k] * W;
      }
      if (sw > 0.0) {
        P->p[w] = (sp + HbsphDot(d, sim->body, srr)) / sw;
        /* At a free surface the pressure is zero; above it a wall's extrapolation falls below zero and would
           pull the fluid up the wall (a spurious circulation, growing in a tank at rest): no tension. */
        if (sim->terms.free_surface) P->p[w] = PetscMax(P->p[w], 0.0);
        P->rho[w] = HbsphEOSDensity(&sim->eos, P->p[w]);
        if (P->rho[w] <= 0.0) P->rho[w] = sim->eos.rho0 * 1e-3; /* beyond the EOS's tension limit */
      } else {
        P->p[w]   = sim->eos.p_background;
        P->rho[w] = sim->eos.rho0;
      }
    }
    PetscCall(HbsphHaloUpdate(sim->D, P, P->p, 1));
    PetscCall(HbsphHaloUpdate(sim->D, P, P->rho, 1));
  }
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_EOS_WALL, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
