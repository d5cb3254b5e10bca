/* Rheology registry and the per-particle shear rate and effective viscosity.
   (grad u)_i = sum_j V_j (u_j - u_i) (x) grad_i W_ij over all neighbours (walls with their prescribed velocity U_j, or the Morris velocity of -wall_velocity morris, u_j - u_i = -beta (u_i - U_j): HbsphWallBeta);
   gd_i = sqrt(2 D:D); mu_i = mu_eff(gd_i). PHYSICS.md "Rheology". Wall particles get the Shepard average
   of the fluid viscosity next to them (-wall_viscosity shepard), PHYSICS.md "Walls". */
#include <hbsph/hbsph.h>
#include <hbsph/shear.h>

PetscFunctionList HbsphRheologyList = NULL;

PetscErrorCode HbsphRheologyRegisterAll(void)
{
  PetscFunctionBeginUser;
  if (HbsphRheologyList) PetscFunctionReturn(0);
  PetscCall(PetscFunctionListAdd(&HbsphRheologyList, "herschel_bulkley", HbsphRheologyHerschelBulkley));
  PetscCall(PetscFunctionListAdd(&HbsphRheologyList, "bingham", HbsphRheologyBingham));
  PetscCall(PetscFunctionListAdd(&HbsphRheologyList, "power_law", HbsphRheologyPowerLaw));
  PetscCall(PetscFunctionListAdd(&HbsphRheologyList, "newtonian", HbsphRheologyNewtonian));
  PetscCall(PetscFunctionListAdd(&HbsphRheologyList, "papanastasiou", HbsphRheologyPapanastasiou));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphRheologyFinalizePackage(void)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListDestroy(&HbsphRheologyList));
  PetscFunctionReturn(0);
}

/* The velocity gradient, shear rate and viscosity of the owned fluid particles (d and the wall velocity
   fixed by the dispatch), over each row's pairs within the support, without per-pair branches: the
   velocity difference is -w_j (u_i - u_j) with w_j = 1 for a fluid neighbour and beta for a wall (1 at
   rest or moving, HbsphWallBeta with -wall_velocity morris), which is bitwise u_j - u_i and
   -beta (u_i - U_j). */
HBSPH_INLINE void ShearRateLoop(const PetscInt d, const PetscBool morris, HbsphSim sim, const PetscReal *u_, PetscReal *Gout)
{
  HbsphParticles *P = sim->P;
  const PetscReal *restrict x = P->x, *restrict u = u_, *restrict vol = P->vol, *restrict kind = P->kind, *restrict F = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  const PetscInt      nf   = P->n_fluid;

  for (PetscInt i = 0; i < nf; i++) {
    PetscReal G[9] = {0}, dmu, xi[HBSPH_MAX_DIM], ui[HBSPH_MAX_DIM];
    for (PetscInt k = 0; k < d; k++) {
      xi[k] = x[i * d + k];
      ui[k] = u[i * d + k];
    }
    for (PetscInt q = offset[i]; q < act[i]; q++) {
      const PetscInt j = idx[q];
      PetscReal      rij[HBSPH_MAX_DIM];
      for (PetscInt k = 0; k < d; k++) rij[k] = xi[k] - x[j * d + k]; /* F(r) is cached per pair */
      const PetscReal Fq = F[q], Vj = vol[j];
      const PetscBool fluid = (PetscBool)(kind[j] == (PetscReal)HBSPH_KIND_FLUID);
      const PetscReal wj    = (fluid || !morris) ? 1.0 : HbsphWallBeta(sim, i, j);
      for (PetscInt a = 0; a < d; a++) {
        const PetscReal dua = -wj * (ui[a] - u[j * d + a]) * Vj * Fq;
        for (PetscInt b = 0; b < d; b++) G[a * d + b] += dua * rij[b];
      }
    }
    P->gd[i] = HbsphShearRate(d, G);
    sim->mu_fn(&sim->rheo, P->gd[i], &P->mu[i], &dmu);
    if (Gout)
      for (PetscInt k = 0; k < d * d; k++) Gout[i * d * d + k] = G[k];
  }
}

/* Shear rate and viscosity of owned fluid particles from the velocity field u (owned + ghosts, halo
   current); mu is then refreshed on the ghosts. If G is given, the velocity gradients are kept there
   (dim*dim per owned fluid particle). */
PetscErrorCode HbsphComputeShearRate(HbsphSim sim, const PetscReal *u, PetscReal *Gout)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_RHEOLOGY, 0, 0, 0, 0));
  if (sim->wall_vel == HBSPH_WALL_VEL_MORRIS) HBSPH_DIM_DISPATCH(d, ShearRateLoop, PETSC_TRUE, sim, u, Gout);
  else HBSPH_DIM_DISPATCH(d, ShearRateLoop, PETSC_FALSE, sim, u, Gout);
  PetscCall(HbsphHaloUpdate(sim->D, P, P->mu, 1));
  if (sim->terms.walls && sim->wall_visc == HBSPH_WALL_VISC_SHEPARD) {
    /* Walls: the kernel-weighted (Shepard) average of the fluid viscosity within their support. */
    for (PetscInt w = P->n_fluid; w < P->n_owned; w++) {
      PetscReal sw = 0.0, smu = 0.0, rwf[HBSPH_MAX_DIM];
      for (PetscInt q = sim->N->offset[w]; q < sim->N->act[w]; q++) { /* the pairs within the support */
        const PetscInt f = sim->N->idx[q];
        if (!HbsphIsFluid(P, f)) continue;
        const PetscReal W = HbsphKernelW(&sim->kernel, PetscSqrtReal(HbsphPairSeparation(d, &P->x[w * d], &P->x[f * d], rwf)));
        sw += W;
        smu += W * P->mu[f];
      }
      P->mu[w] = sw > 0.0 ? smu / sw : 0.0; /* no fluid in reach: no fluid particle uses it either */
    }
    PetscCall(HbsphHaloUpdate(sim->D, P, P->mu, 1));
  }
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_RHEOLOGY, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
