/* delta-SPH continuity, PHYSICS.md "Equation of state and continuity":
     D rho_i/Dt = -rho_i sum_j (u_j - u_i) . grad_i W_ij V_j + delta h c0 D_i,   (u: with particle shifting
     the velocity -shift_continuity names, the particles' transport velocity, the flow's plus the shifting
     displacement over the step, or the flow's alone)
     D_i = 2 sum_j psi_ij (r_ji . grad_i W_ij) / r^2 V_j,  psi_ij = (rho_j - rho_i) - (<grad rho>_i + <grad rho>_j) . r_ji / 2,
     <grad rho>_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j,  L_i = [ sum_j grad_i W_ij (x) r_ji V_j ]^-1.
   The divergence runs over all neighbours; a wall particle shows the fluid the normal component of its
   prescribed velocity, (U_j . n_j) n_j (no penetration): a wall's tangential motion (a sliding lid) shears
   the fluid through the viscous term and compresses nothing, while its full velocity would, wherever the
   lattice of wall particles does not cancel it pairwise (the ends of a lid, where the corner particles are
   at rest). The diffusive term and the renormalised gradient run over fluid neighbours only, since wall
   densities are set by the wall pressure, not evolved. */
#include <hbsph/hbsph.h>
#include <hbsph/free_surface.h>
#include <hbsph/operators.h>

/* The pair loops below run over each row's pairs within the support (HbsphNeighbours act[]), with the
   row's own data and the arrays in restrict locals (nothing a store could alias is reloaded per pair),
   and without per-pair branches: a fluid-only sum multiplies the neighbour's volume by its fluid mask
   (1 or 0), which leaves every fluid pair's product bitwise as it was and adds an exact zero for a wall. */
static inline PetscReal FluidMask(PetscReal kind)
{
  return kind == (PetscReal)HBSPH_KIND_FLUID ? 1.0 : 0.0;
}

HBSPH_INLINE void DensityGradientLoop(const PetscInt d, HbsphSim sim, const PetscBool free_surface)
{
  const HbsphParticles *P = sim->P;
  const PetscReal *restrict x = P->x, *restrict rho = P->rho, *restrict vol = P->vol, *restrict kind = P->kind, *restrict F = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  PetscReal *restrict gradrho = P->gradrho;
  const PetscInt      nf      = P->n_fluid;

  for (PetscInt i = 0; i < nf; i++) {
    PetscReal       M[9] = {0}, Minv[9], g[HBSPH_MAX_DIM] = {0, 0, 0}, xi[HBSPH_MAX_DIM];
    const PetscReal rhoi = rho[i];
    for (PetscInt k = 0; k < d; k++) xi[k] = x[i * d + k];
    for (PetscInt q = offset[i]; q < act[i]; q++) {
      const PetscInt j = idx[q];
      PetscReal      rji[HBSPH_MAX_DIM];
      for (PetscInt k = 0; k < d; k++) rji[k] = x[j * d + k] - xi[k];
      const PetscReal Fq = F[q], Vj = vol[j] * FluidMask(kind[j]), drho = rho[j] - rhoi;
      /* grad_i W_ij = F r_ij = -F r_ji */
      for (PetscInt a = 0; a < d; a++) {
        const PetscReal gw = -Fq * rji[a] * Vj;
        g[a] += drho * gw;
        for (PetscInt b = 0; b < d; b++) M[a * d + b] += gw * rji[b];
      }
    }
    /* With a free surface, where the fluid support is truncated, nearly empty (a splash) or one-sided, M
       is near singular: its floored inverse (free_surface.h) keeps |L| <= 1/0.2 there and is exact
       wherever M is well conditioned. Without one, a singular M drops the correction as before. */
    if (free_surface) {
      (void)HbsphRenormalisationInverse(d, M, HBSPH_FS_LAMBDA_FLOOR, Minv);
      for (PetscInt a = 0; a < d; a++) {
        PetscReal s = 0.0;
        for (PetscInt b = 0; b < d; b++) s += Minv[a * d + b] * g[b];
        gradrho[i * d + a] = s;
      }
    } else if (HbsphInvertMatrix(d, M, Minv)) {
      for (PetscInt a = 0; a < d; a++) {
        PetscReal s = 0.0;
        for (PetscInt b = 0; b < d; b++) s += Minv[a * d + b] * g[b];
        gradrho[i * d + a] = s;
      }
    } else
      for (PetscInt a = 0; a < d; a++) gradrho[i * d + a] = 0.0;
  }
}

PetscErrorCode HbsphComputeDensityGradient(HbsphSim sim)
{
  HbsphParticles *P = sim->P;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_DENSITY_GRADIENT, 0, 0, 0, 0));
  if (sim->terms.free_surface) HBSPH_DIM_DISPATCH(P->dim, DensityGradientLoop, sim, PETSC_TRUE);
  else HBSPH_DIM_DISPATCH(P->dim, DensityGradientLoop, sim, PETSC_FALSE);
  PetscCall(HbsphHaloUpdate(sim->D, P, P->gradrho, P->dim));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_DENSITY_GRADIENT, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

HBSPH_INLINE void ContinuityLoop(const PetscInt d, const PetscBool delta_sph, HbsphSim sim, const PetscReal *u_)
{
  const HbsphParticles *P = sim->P;
  const PetscReal *restrict x = P->x, *restrict u = u_, *restrict rho = P->rho, *restrict vol = P->vol, *restrict kind = P->kind, *restrict gradrho = P->gradrho, *restrict wnormal = P->wnormal, *restrict F = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  PetscReal *restrict drho = P->drho;
  const PetscReal     coef = sim->delta * sim->h * sim->eos.c0;
  const PetscInt      nf   = P->n_fluid;

  for (PetscInt i = 0; i < nf; i++) {
    PetscReal       div = 0.0, Di = 0.0, xi[HBSPH_MAX_DIM], ui[HBSPH_MAX_DIM], gi[HBSPH_MAX_DIM];
    const PetscReal rhoi = rho[i];
    for (PetscInt k = 0; k < d; k++) {
      xi[k] = x[i * d + k];
      ui[k] = u[i * d + k];
      gi[k] = gradrho[i * d + k];
    }
    for (PetscInt q = offset[i]; q < act[i]; q++) {
      const PetscInt j = idx[q];
      PetscReal      rij[HBSPH_MAX_DIM], du = 0.0, un = 0.0;
      for (PetscInt k = 0; k < d; k++) rij[k] = xi[k] - x[j * d + k]; /* F(r) is cached per pair */
      const PetscReal Fq = F[q], Vj = vol[j];
      const PetscBool fluid = (PetscBool)(kind[j] == (PetscReal)HBSPH_KIND_FLUID);
      /* the velocity j shows: its own (fluid) or the normal part of its prescribed one, (U_j . n_j) n_j (wall),
         selected, not branched on; HbsphDot's order */
      for (PetscInt k = 0; k < d; k++) un += u[j * d + k] * wnormal[j * d + k];
      for (PetscInt k = 0; k < d; k++) du += ((fluid ? u[j * d + k] : un * wnormal[j * d + k]) - ui[k]) * Fq * rij[k];
      div += du * Vj;
      if (delta_sph) { /* over fluid neighbours: the wall's volume masked to zero */
        PetscReal psi = rho[j] - rhoi;
        for (PetscInt k = 0; k < d; k++) psi -= 0.5 * (gi[k] + gradrho[j * d + k]) * (-rij[k]);
        Di += 2.0 * psi * (-Fq) * (Vj * FluidMask(kind[j])); /* (r_ji . grad_i W_ij) / r^2 = -F */
      }
    }
    drho[i] = -rhoi * div + coef * Di;
  }
}

PetscErrorCode HbsphComputeContinuity(HbsphSim sim, const PetscReal *u)
{
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_CONTINUITY, 0, 0, 0, 0));
  if (sim->terms.delta_sph) HBSPH_DIM_DISPATCH(sim->P->dim, ContinuityLoop, PETSC_TRUE, sim, u);
  else HBSPH_DIM_DISPATCH(sim->P->dim, ContinuityLoop, PETSC_FALSE, sim, u);
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_CONTINUITY, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
