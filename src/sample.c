/* Sampling the particle velocity at arbitrary points (scene reports: centrelines, fronts, surfaces) by a
   Shepard-normalised SPH interpolation, u(x) = sum_j V_j u_j W(x - x_j) / sum_j V_j W(x - x_j) over the
   owned particles of every rank, fluid and walls (walls with their prescribed velocity). Each rank bins its
   owned particles in cells of the kernel's support and sums over the cells next to each point; the sums
   are reduced over ranks, so every rank gets the same result. A point with no particle in reach gets
   u = 0 and Shepard sum 0. HbsphSampleField does the same for any per-particle field (e.g. the pressure,
   walls carrying the wall pressure), optionally over the fluid alone (its Shepard sum is then the fluid's
   kernel-weighted volume fraction, about 1 inside the fluid and 1/2 on a flat free surface). */
#include <hbsph/hbsph.h>

PetscErrorCode HbsphSampleVelocity(HbsphSim sim, PetscInt n, const PetscReal *x, PetscReal *u, PetscReal *shepard)
{
  PetscFunctionBeginUser;
  PetscCall(HbsphSampleField(sim, n, x, sim->P->u, sim->P->dim, PETSC_FALSE, u, shepard));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSampleField(HbsphSim sim, PetscInt n, const PetscReal *x, const PetscReal *field, PetscInt bs, PetscBool fluid_only, PetscReal *value, PetscReal *shepard)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim, w = bs + 1, np = P->n_owned;
  const PetscReal R = sim->kernel.support, R2 = R * R;
  PetscReal      *sum, lo[HBSPH_MAX_DIM] = {0, 0, 0}, hi[HBSPH_MAX_DIM] = {0, 0, 0};
  PetscInt        nc[HBSPH_MAX_DIM] = {1, 1, 1}, ncells = 1, *start, *order, *cell;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc1(n * w, &sum));
  for (PetscInt k = 0; k < d; k++) {
    lo[k] = PETSC_MAX_REAL;
    hi[k] = PETSC_MIN_REAL;
  }
  for (PetscInt j = 0; j < np; j++)
    for (PetscInt k = 0; k < d; k++) {
      lo[k] = PetscMin(lo[k], P->x[j * d + k]);
      hi[k] = PetscMax(hi[k], P->x[j * d + k]);
    }
  if (np) {
    PetscReal wc = R;
    for (;;) { /* cells of width >= the support, no more of them than about the particles */
      ncells = 1;
      for (PetscInt k = 0; k < d; k++) {
        nc[k] = (PetscInt)PetscFloorReal((hi[k] - lo[k]) / wc) + 1;
        ncells *= nc[k];
      }
      if (ncells <= 4 * np + 64) break;
      wc *= 2.0;
    }
    PetscCall(PetscCalloc1(ncells + 1, &start));
    PetscCall(PetscMalloc2(np, &order, np, &cell));
    for (PetscInt j = 0; j < np; j++) {
      PetscInt c = 0;
      for (PetscInt k = d - 1; k >= 0; k--) c = c * nc[k] + PetscMin(nc[k] - 1, (PetscInt)((P->x[j * d + k] - lo[k]) / wc));
      cell[j] = c;
      start[c + 1]++;
    }
    for (PetscInt c = 0; c < ncells; c++) start[c + 1] += start[c];
    for (PetscInt j = 0; j < np; j++) order[start[cell[j]]++] = j;
    for (PetscInt c = ncells; c > 0; c--) start[c] = start[c - 1];
    start[0] = 0;
    for (PetscInt q = 0; q < n; q++) {
      PetscReal *s = &sum[q * w];
      PetscInt   c0[HBSPH_MAX_DIM] = {0, 0, 0}, c1[HBSPH_MAX_DIM] = {0, 0, 0}, ic[HBSPH_MAX_DIM];
      PetscBool  outside = PETSC_FALSE;
      for (PetscInt k = 0; k < d; k++) {
        const PetscReal t = (x[q * d + k] - lo[k]) / wc;
        if (t < -1.0 || t > nc[k] + 1.0) outside = PETSC_TRUE;
        c0[k] = PetscMax(0, (PetscInt)PetscFloorReal(t) - 1);
        c1[k] = PetscMin(nc[k] - 1, (PetscInt)PetscFloorReal(t) + 1);
      }
      if (outside) continue;
      for (ic[2] = d == 3 ? c0[2] : 0; ic[2] <= (d == 3 ? c1[2] : 0); ic[2]++)
        for (ic[1] = c0[1]; ic[1] <= c1[1]; ic[1]++)
          for (ic[0] = c0[0]; ic[0] <= c1[0]; ic[0]++) {
            const PetscInt c = ic[0] + nc[0] * (ic[1] + nc[1] * ic[2]);
            for (PetscInt p = start[c]; p < start[c + 1]; p++) {
              const PetscInt  j = order[p];
              PetscReal       r[HBSPH_MAX_DIM];
              const PetscReal r2 = HbsphPairSeparation(d, &x[q * d], &P->x[j * d], r);
              if (r2 >= R2 || (fluid_only && !HbsphIsFluid(P, j))) continue;
              const PetscReal VW = P->mass[j] / P->rho[j] * HbsphKernelW(&sim->kernel, PetscSqrtReal(r2));
              for (PetscInt k = 0; k < bs; k++) s[k] += VW * field[j * bs + k];
              s[bs] += VW;
            }
          }
    }
    PetscCall(PetscFree(start));
    PetscCall(PetscFree2(order, cell));
  }
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, sum, (PetscMPIInt)(n * w), MPIU_REAL, MPIU_SUM, sim->comm));
  for (PetscInt q = 0; q < n; q++) {
    const PetscReal *s = &sum[q * w];
    if (value)
      for (PetscInt k = 0; k < bs; k++) value[q * bs + k] = s[bs] > 0.0 ? s[k] / s[bs] : 0.0;
    if (shepard) shepard[q] = s[bs];
  }
  PetscCall(PetscFree(sum));
  PetscFunctionReturn(0);
}
