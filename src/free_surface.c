/* Free-surface detection (Marrone et al. 2010; include/hbsph/free_surface.h), run only for scenes with a
   free surface (sim->terms.free_surface), once per step at the positions of its start:
     1. B_i = sum_j grad_i W_ij (x) r_ji V_j over all neighbours (fluid and wall), lambda_i its smallest
        eigenvalue (symmetric part), L_i its floored inverse, n_i = -L_i sum_j grad_i W_ij V_j normalised
        (the outward normal: the kernel sum falls towards the surface);
     2. surface if lambda_i <= 0.2, interior if lambda_i > 0.75, otherwise surface if no neighbour lies in
        the scan region beyond x_i along n_i (HbsphFreeSurfaceInScan; a degenerate normal counts as
        surface);
     3. the vicinity: the particles that are not on the surface but have a surface particle within their
        kernel support (the ghosts' classes come through the halo).
   The class goes to P->fs, the normal to P->fsn, lambda to P->lambda (snapshots: free_surface). Particle
   shifting removes the normal component of its displacement in the surface and its vicinity
   (src/shifting.c). */
#include <hbsph/hbsph.h>
#include <hbsph/free_surface.h>

HBSPH_INLINE void DetectLoop(const PetscInt d, HbsphSim sim)
{
  HbsphParticles *P  = sim->P;
  const PetscReal hs = sim->kernel.support / 3.0;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal B[9] = {0}, L[9], gc[HBSPH_MAX_DIM] = {0, 0, 0}, n[HBSPH_MAX_DIM] = {0, 0, 0}, n2 = 0.0, lambda;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt  j = sim->N->idx[q];
      const PetscReal F = sim->N->F[q], Vj = P->vol[j];
      PetscReal       rji[HBSPH_MAX_DIM];
      if (F == 0.0) continue;
      (void)HbsphPairSeparation(d, &P->x[j * d], &P->x[i * d], rji);
      for (PetscInt a = 0; a < d; a++) {
        const PetscReal gw = -F * rji[a] * Vj; /* grad_i W_ij V_j, grad_i W_ij = F r_ij */
        gc[a] += gw;
        for (PetscInt b = 0; b < d; b++) B[a * d + b] += gw * rji[b];
      }
    }
    lambda = HbsphRenormalisationInverse(d, B, HBSPH_FS_LAMBDA_FLOOR, L);
    for (PetscInt a = 0; a < d; a++) {
      for (PetscInt b = 0; b < d; b++) n[a] -= L[a * d + b] * gc[b];
      n2 += n[a] * n[a];
    }
    if (n2 > 0.0)
      for (PetscInt a = 0; a < d; a++) n[a] /= PetscSqrtReal(n2);
    P->lambda[i] = lambda;
    for (PetscInt a = 0; a < d; a++) P->fsn[i * d + a] = n[a];
    if (lambda <= HBSPH_FS_LAMBDA_SURFACE) P->fs[i] = HBSPH_FS_SURFACE;
    else if (lambda > HBSPH_FS_LAMBDA_INTERIOR) P->fs[i] = HBSPH_FS_INTERIOR;
    else {
      PetscBool covered = PETSC_FALSE;
      if (n2 > 0.0)
        for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1] && !covered; q++) {
          const PetscInt j = sim->N->idx[q];
          PetscReal      rji[HBSPH_MAX_DIM];
          if (sim->N->F[q] == 0.0) continue;
          (void)HbsphPairSeparation(d, &P->x[j * d], &P->x[i * d], rji);
          covered = HbsphFreeSurfaceInScan(d, n, rji, hs);
        }
      P->fs[i] = covered ? HBSPH_FS_INTERIOR : HBSPH_FS_SURFACE;
    }
  }
}

HBSPH_INLINE void VicinityLoop(const PetscInt d, HbsphSim sim)
{
  HbsphParticles *P = sim->P;

  (void)d;
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    if (P->fs[i] == HBSPH_FS_SURFACE) continue;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt j = sim->N->idx[q];
      if (sim->N->F[q] != 0.0 && P->fs[j] == HBSPH_FS_SURFACE) {
        P->fs[i] = HBSPH_FS_VICINITY;
        break;
      }
    }
  }
}

/* The classes, normals and lambda of the owned fluid particles (walls: interior, no normal), from the
   current positions and volumes (P->vol) with the neighbour lists' kernel factors; the ghosts' classes
   are refreshed in between the two passes. Collective. */
PetscErrorCode HbsphComputeFreeSurface(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_FREE_SURFACE, 0, 0, 0, 0));
  HBSPH_DIM_DISPATCH(d, DetectLoop, sim);
  for (PetscInt w = P->n_fluid; w < P->n_owned; w++) {
    P->fs[w]     = HBSPH_FS_INTERIOR;
    P->lambda[w] = 1.0;
    for (PetscInt a = 0; a < d; a++) P->fsn[w * d + a] = 0.0;
  }
  PetscCall(HbsphHaloUpdate(sim->D, P, P->fs, 1));
  HBSPH_DIM_DISPATCH(d, VicinityLoop, sim);
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_FREE_SURFACE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
