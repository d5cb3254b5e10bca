/* The per-step matrices of the viscous operator options (operators.h, docs/OPERATORS.md), from positions,
   volumes and densities, which stay fixed within a step (and within the implicit solve):
     R_i  = M_i^-1, the gradient matrix: M_i = sum_j V_j e_ij (x) grad_i W_ij with e = r_ji (-shear_gradient
            corrected; I for sph) and, for -wall_velocity quadratic, minus sum_walls V_j v_ij (x) grad_i W_ij;
     n_i  = rho_i sum_j K_ij r^2 / (2d) of -visc_operator normalised (refreshed on the ghosts: pair weight 2/(n_i + n_j));
     A_i  and s1_i = sum_j K_ij (A_i : e e) r_ji of -visc_operator consistent;
     b_i, 1/s_i of the interpolation of -shear_gradient deconvolved.
   Free-slip walls (HBSPH_KIND_SLIP_WALL) are left out of every sum here: their pair terms in the viscous
   term and the velocity gradient have no tangential part (HbsphSlipWallDifference), so for the tangential
   velocity the operators see them as a free surface does its missing neighbours (zero tangential traction;
   the incline's closed form checks that treatment); their normal part enters the sums S_i and a_v,i
   without a counterpart here. */
#include <hbsph/hbsph.h>

HBSPH_INLINE void OperatorGeometryLoop(const PetscInt d, HbsphSim sim)
{
  HbsphParticles *P         = sim->P;
  const PetscBool corrected = (PetscBool)(sim->shear_gradient != HBSPH_GRADIENT_SPH);
  const PetscBool deconv    = (PetscBool)(sim->shear_gradient == HBSPH_GRADIENT_DECONVOLVED);
  const PetscBool quadratic = (PetscBool)(sim->wall_vel == HBSPH_WALL_VEL_QUADRATIC);
  const PetscBool need_R    = sim->need_R;
  const HbsphViscOperator op = sim->visc_op;
  const PetscInt  ns        = HbsphSymSize(d);
  /* the arrays and constants in locals, the pairs within the support only ([offset, act): those with
     F != 0, in the list's order, so the sums are bitwise those over the whole row with F == 0 skipped) */
  const PetscReal *restrict x = P->x, *restrict vol = P->vol, *restrict mass = P->mass, *restrict rho = P->rho, *restrict kind = P->kind, *restrict Fq = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  const PetscReal eta2 = sim->eta2;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal M[9] = {0}, nl = 0.0, Mc[HBSPH_SYM_MAX * HBSPH_SYM_MAX] = {0}, M1[HBSPH_MAX_DIM] = {0, 0, 0}, M2[9] = {0}, xi[HBSPH_MAX_DIM];
    const PetscReal rhoi = rho[i];
    if (!corrected)
      for (PetscInt a = 0; a < d; a++) M[a * d + a] = 1.0;
    for (PetscInt a = 0; a < d; a++) xi[a] = x[i * d + a];
    for (PetscInt q = offset[i]; q < act[i]; q++) {
      const PetscInt  j = idx[q];
      const PetscReal F = Fq[q];
      const PetscBool fluid = (PetscBool)(kind[j] == (PetscReal)HBSPH_KIND_FLUID); /* HbsphIsFluid */
      PetscReal       rij[HBSPH_MAX_DIM], rji[HBSPH_MAX_DIM], e[HBSPH_MAX_DIM];
      if (kind[j] == (PetscReal)HBSPH_KIND_SLIP_WALL) continue; /* absent, as at a free surface (its pair terms are 0) */
      const PetscReal r2 = HbsphPairSeparation(d, xi, &x[j * d], rij);
      for (PetscInt a = 0; a < d; a++) rji[a] = -rij[a];
      if (need_R) {
        PetscBool add = corrected;
        for (PetscInt a = 0; a < d; a++) e[a] = corrected ? rji[a] : 0.0;
        if (quadratic && !fluid) {
          PetscReal v[HBSPH_MAX_DIM], n[HBSPH_MAX_DIM];
          (void)HbsphWallPairGeometry(sim, i, j, n);
          HbsphQuadraticWallVector(d, HbsphWallBeta(sim, i, j), P->wdist[j], n, rji, v);
          for (PetscInt a = 0; a < d; a++) e[a] -= v[a];
          add = PETSC_TRUE;
        }
        if (add) HbsphGradientMatrixAdd(d, vol[j], F, rij, e, M);
      }
      if (deconv && fluid) HbsphInterpolationMomentsAdd(d, vol[j], HbsphKernelW(&sim->kernel, PetscSqrtReal(r2)), rji, M1, M2);
      if (op != HBSPH_VISC_OP_MORRIS) {
        /* rho_i K: the moments are those of the Laplacian, K without the 1/rho_i of the acceleration (n_i = 1
           in the continuum at any rho0; without rho_i the viscous term came out rho0 times too large) */
        const PetscReal K = rhoi * HbsphViscousK(mass[j], rhoi, rho[j], F, r2, eta2);
        if (op == HBSPH_VISC_OP_NORMALISED) nl += HbsphLaplacianMoment(d, K, r2);
        else HbsphConsistentMatrixAdd(d, K, rij, r2, Mc);
      }
    }
    if (sim->need_R && !HbsphInvertMatrix(d, M, &P->R[i * d * d])) {
      /* too few neighbours to renormalise (never on the channel): the plain SPH gradient */
      for (PetscInt k = 0; k < d * d; k++) P->R[i * d * d + k] = (k % (d + 1)) == 0 ? 1.0 : 0.0;
    }
    if (deconv) {
      /* b_i, then 1/s_i with s_i = V_i W(0) + sum_j V_j W_ij (1 + b_i . r_ji) */
      PetscReal *b = &P->mls[i * (HBSPH_MAX_DIM + 1)], s = P->vol[i] * HbsphKernelW(&sim->kernel, 0.0);
      HbsphInterpolationCorrection(d, M1, M2, b);
      for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
        const PetscInt j = sim->N->idx[q];
        if (sim->N->F[q] == 0.0 || !HbsphIsFluid(P, j)) continue;
        PetscReal       rji[HBSPH_MAX_DIM];
        const PetscReal r2 = HbsphPairSeparation(d, &P->x[j * d], &P->x[i * d], rji);
        s += HbsphInterpolationWeight(d, P->vol[j], HbsphKernelW(&sim->kernel, PetscSqrtReal(r2)), b, rji);
      }
      b[HBSPH_MAX_DIM] = 1.0 / s;
    }
    if (sim->visc_op == HBSPH_VISC_OP_NORMALISED) P->nlap[i] = nl;
    if (sim->visc_op == HBSPH_VISC_OP_CONSISTENT) {
      PetscReal *A = &P->acons[i * HBSPH_SYM_MAX], s[HBSPH_MAX_DIM] = {0, 0, 0};
      if (!HbsphConsistentSolve(d, Mc, A)) {
        /* degenerate neighbourhood: the normalised weight of an isotropic second moment */
        PetscReal tr = 0.0;
        for (PetscInt k = 0; k < d; k++) tr += Mc[k * ns + k];
        for (PetscInt k = 0; k < ns; k++) A[k] = (k < d && tr > 0.0) ? (PetscReal)d / tr : 0.0;
      }
      for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
        const PetscInt j = sim->N->idx[q];
        const PetscReal F = sim->N->F[q];
        if (F == 0.0 || P->kind[j] == (PetscReal)HBSPH_KIND_SLIP_WALL) continue;
        PetscReal       rij[HBSPH_MAX_DIM];
        const PetscReal r2 = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
        const PetscReal c  = HbsphViscousK(P->mass[j], P->rho[i], P->rho[j], F, r2, sim->eta2) * HbsphConsistentWeight(d, A, rij, r2);
        for (PetscInt a = 0; a < d; a++) s[a] -= c * rij[a];
      }
      for (PetscInt a = 0; a < d; a++) P->s1[i * d + a] = s[a];
    }
  }
}

PetscErrorCode HbsphUpdateOperatorGeometry(HbsphSim sim)
{
  PetscFunctionBeginUser;
  if (!sim->need_R && sim->visc_op == HBSPH_VISC_OP_MORRIS) PetscFunctionReturn(0); /* the paper's operators */
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_OPERATOR_GEOMETRY, 0, 0, 0, 0));
  HBSPH_DIM_DISPATCH(sim->P->dim, OperatorGeometryLoop, sim);
  if (sim->visc_op == HBSPH_VISC_OP_NORMALISED) PetscCall(HbsphHaloUpdate(sim->D, sim->P, sim->P->nlap, 1));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_OPERATOR_GEOMETRY, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
