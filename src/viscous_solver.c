/* The implicit viscous step as one SNES, PHYSICS.md "Viscous step". For the owned fluid velocities u,
     F_i(u) = w_i [ u_i - b_i - theta dt a_v,i(u) ],   b = u* + (1 - theta) dt a_v(u*),   w_i = rho_i / rho0,
   where mu_eff in a_v depends on u through the shear rate. The weight w_i makes the Picard matrix
     A(u) = diag(w) - theta dt diag(w) L(mu(u)),   F(u) = A(u) u - diag(w) b,
   exactly symmetric for equal masses (w_i K_ij = w_j K_ji), so CG with AMG applies; at rho = rho0 the
   weight is 1 and nrichardson with damping 1 is the paper's fixed point u <- u* + dt [...].
   Newton's method uses A as the Jacobian (Picard), as the preconditioner of the matrix-free Jacobian
   (JFNK, -snes_mf_operator), or only its diagonal (a nonlinear Jacobi sweep). */
#include <hbsph/viscous_terms.h>

const char *const HbsphViscSolverPresets[] = {"fixedpoint", "jacobi", "picard", "newton", "HbsphViscSolverPreset", "HBSPH_VISC_SOLVER_", NULL};

struct _n_HbsphViscousSolver {
  HbsphSim         sim;
  SNES             snes;
  Vec              U, B;
  Mat              A;
  PetscInt         rstart;    /* first global block row owned here */
  PetscBool        predictor; /* extrapolated initial guess */
  /* The state at the first Picard matrix of this layout: GAMG keeps the prolongator it builds from that
     matrix for the rest of the layout (-pc_gamg_reuse_interpolation), so a restart sets its preconditioner
     up from the same state (HbsphViscousSolverPrime) to continue bitwise. */
  PetscBool        have_first;
  PetscReal       *u_first, *rho_first, dt_first; /* owned fluid velocities, owned densities, the step */
};

static PetscErrorCode LoadVelocity(HbsphViscousSolver vs, Vec U)
{
  HbsphSim           sim = vs->sim;
  const PetscScalar *u;
  PetscInt           n;

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(U, &n));
  PetscCall(VecGetArrayRead(U, &u));
  PetscCall(PetscArraycpy(sim->P->u, u, n));
  PetscCall(VecRestoreArrayRead(U, &u));
  PetscCall(HbsphHaloUpdate(sim->D, sim->P, sim->P->u, sim->dim));
  PetscCall(HbsphComputeShearRate(sim, sim->P->u, NULL));
  PetscFunctionReturn(0);
}

static PetscErrorCode FormFunction(SNES snes, Vec U, Vec F, void *ctx)
{
  HbsphViscousSolver vs  = (HbsphViscousSolver)ctx;
  HbsphSim           sim = vs->sim;
  HbsphParticles    *P   = sim->P;
  const PetscInt     d   = P->dim;
  const PetscReal    tdt = sim->theta * sim->dt;
  const PetscScalar *b;
  PetscScalar       *f;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_RESIDUAL, 0, 0, 0, 0));
  PetscCall(LoadVelocity(vs, U));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  PetscCall(VecGetArrayRead(vs->B, &b));
  PetscCall(VecGetArray(F, &f));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal w = P->rho[i] / sim->eos.rho0;
    for (PetscInt k = 0; k < d; k++) f[i * d + k] = w * (P->u[i * d + k] - b[i * d + k] - tdt * P->av[i * d + k]);
  }
  PetscCall(VecRestoreArray(F, &f));
  PetscCall(VecRestoreArrayRead(vs->B, &b));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_RESIDUAL, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* The Picard matrix A(u) at the viscosities of u (one scalar row per particle, the same for each
   component): with c_ij = theta dt w_i K_ij w_ij mu_ij of HbsphViscousPair (viscous_terms.h),
     A_ii = w_i + sum_j c_ij [fluid j] + sum_j c_ij f_ij [wall j],   A_ij = -c_ij (fluid j),
   plus, for quadratic walls and the consistent operator, the dependence of the residual on G_i = S_i R_i:
   the residual holds G_i tau'_i, tau'_i = -sum_walls c_ij v_ij + theta dt w_i mu_i s1_i, which is
   sum_j du0_ij V_j (grad_i W_ij . R_i tau'_i) with du0 the differences without the G_i v terms. With frozen
   viscosities the residual is then exactly F(u) = A u - W b (ctest mpi_terms). */
HBSPH_INLINE void PicardRow(const PetscInt d, HbsphSim sim, PetscInt i, PetscReal tdt, PetscInt *n_out, PetscInt *cols, PetscReal *vals, PetscInt rstart)
{
  HbsphParticles *P    = sim->P;
  const PetscReal w    = P->rho[i] / sim->eos.rho0;
  const PetscBool grad = (PetscBool)(sim->wall_vel == HBSPH_WALL_VEL_QUADRATIC || sim->visc_op == HBSPH_VISC_OP_CONSISTENT);
  PetscReal       diag = w, tau[HBSPH_MAX_DIM] = {0, 0, 0};
  PetscInt        n    = 0;

  for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
    const PetscInt       j = sim->N->idx[q];
    HbsphViscousPairTerm t;
    /* pairs beyond the support too (c = 0): the nonzero pattern stays that of the neighbour lists */
    HbsphViscousPair(d, sim, i, q, P->u, &t);
    const PetscReal c = tdt * w * t.c;
    if (t.fluid) {
      diag += c;
      cols[n]   = P->row[j];
      vals[n++] = -c;
    } else {
      diag += c * t.fdiag;
      if (t.quadratic)
        for (PetscInt a = 0; a < d; a++) tau[a] -= c * t.v[a];
    }
  }
  if (grad) {
    PetscReal Rt[HBSPH_MAX_DIM] = {0, 0, 0};
    if (sim->visc_op == HBSPH_VISC_OP_CONSISTENT)
      for (PetscInt a = 0; a < d; a++) tau[a] += tdt * w * P->mu[i] * P->s1[i * d + a];
    for (PetscInt a = 0; a < d; a++)
      for (PetscInt b = 0; b < d; b++) Rt[a] += (sim->need_R ? P->R[i * d * d + a * d + b] : (PetscReal)(a == b)) * tau[b];
    PetscInt m = 0;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt j = sim->N->idx[q];
      const PetscReal F = sim->N->F[q];
      PetscReal       rij[HBSPH_MAX_DIM];
      (void)HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
      const PetscReal g = P->vol[j] * F * HbsphDot(d, rij, Rt); /* V_j grad_i W_ij . R_i tau'_i */
      if (HbsphIsFluid(P, j)) {
        vals[m++] += g;
        diag -= g;
      } else diag -= g * HbsphWallFactor(sim, i, j);
    }
  }
  cols[n]   = rstart + i;
  vals[n++] = diag;
  *n_out    = n;
}

static PetscErrorCode AssemblePicard(HbsphViscousSolver vs, Mat A)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  d   = P->dim;
  const PetscReal tdt = sim->theta * sim->dt;
  PetscInt        maxrow = 0, *cols, *ccols;
  PetscScalar    *vals;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  for (PetscInt i = 0; i < P->n_fluid; i++) maxrow = PetscMax(maxrow, sim->N->offset[i + 1] - sim->N->offset[i]);
  PetscCall(PetscMalloc3(maxrow + 1, &cols, maxrow + 1, &ccols, maxrow + 1, &vals));
  PetscCall(MatZeroEntries(A));
  /* One row at a time (the operator acts on each component alike): the neighbours' couplings, then the
     diagonal, set with one MatSetValues per scalar row. */
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscInt n;
    if (d == 2) PicardRow(2, sim, i, tdt, &n, cols, vals, vs->rstart);
    else PicardRow(3, sim, i, tdt, &n, cols, vals, vs->rstart);
    for (PetscInt k = 0; k < d; k++) {
      const PetscInt row = (vs->rstart + i) * d + k;
      for (PetscInt m = 0; m < n; m++) ccols[m] = cols[m] * d + k;
      PetscCall(MatSetValues(A, 1, &row, n, ccols, vals, ADD_VALUES));
    }
  }
  PetscCall(PetscFree3(cols, ccols, vals));
  PetscCall(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* Keep the state of the first Picard matrix of this layout (see have_first). */
static PetscErrorCode RecordFirst(HbsphViscousSolver vs, Vec U)
{
  HbsphSim           sim = vs->sim;
  const PetscScalar *u;
  PetscInt           n;

  PetscFunctionBeginUser;
  PetscCall(PetscFree2(vs->u_first, vs->rho_first));
  PetscCall(VecGetLocalSize(U, &n));
  PetscCall(PetscMalloc2(n + 1, &vs->u_first, sim->P->n_owned + 1, &vs->rho_first));
  PetscCall(VecGetArrayRead(U, &u));
  PetscCall(PetscArraycpy(vs->u_first, u, n));
  PetscCall(VecRestoreArrayRead(U, &u));
  PetscCall(PetscArraycpy(vs->rho_first, sim->P->rho, sim->P->n_owned));
  vs->dt_first   = sim->dt;
  vs->have_first = PETSC_TRUE;
  PetscFunctionReturn(0);
}

static PetscErrorCode FormJacobian(SNES snes, Vec U, Mat J, Mat Pmat, void *ctx)
{
  HbsphViscousSolver vs = (HbsphViscousSolver)ctx;

  PetscFunctionBeginUser;
  if (!vs->have_first) PetscCall(RecordFirst(vs, U));
  PetscCall(LoadVelocity(vs, U));
  PetscCall(AssemblePicard(vs, Pmat));
  if (J != Pmat) {
    PetscCall(MatAssemblyBegin(J, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(J, MAT_FINAL_ASSEMBLY));
  }
  PetscFunctionReturn(0);
}

/* Vectors, the preallocated matrix and the SNES for the current particle layout and neighbour lists. */
static PetscErrorCode SetUpLayout(HbsphViscousSolver vs)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  d = P->dim, nf = P->n_fluid;
  PetscInt        rend, *dnnz, *onnz;

  PetscFunctionBeginUser;
  PetscCall(SNESDestroy(&vs->snes));
  PetscCall(MatDestroy(&vs->A));
  PetscCall(VecDestroy(&vs->U));
  PetscCall(VecDestroy(&vs->B));
  PetscCallMPI(MPI_Scan(&nf, &rend, 1, MPIU_INT, MPI_SUM, sim->comm));
  vs->rstart = rend - nf;
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) P->row[i] = -1;
  for (PetscInt i = 0; i < nf; i++) P->row[i] = vs->rstart + i;
  PetscCall(HbsphHaloUpdateInt(sim->D, P, P->row));

  PetscCall(VecCreateMPI(sim->comm, nf * d, PETSC_DETERMINE, &vs->U));
  PetscCall(VecSetBlockSize(vs->U, d));
  PetscCall(VecDuplicate(vs->U, &vs->B));

  PetscCall(PetscCalloc2(nf * d, &dnnz, nf * d, &onnz));
  for (PetscInt i = 0; i < nf; i++) {
    PetscInt nd = 1, no = 0;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt r = P->row[sim->N->idx[q]];
      if (r < 0) continue;
      if (r >= vs->rstart && r < rend) nd++;
      else no++;
    }
    for (PetscInt k = 0; k < d; k++) {
      dnnz[i * d + k] = PetscMin(nd, nf);
      onnz[i * d + k] = no;
    }
  }
  PetscCall(MatCreate(sim->comm, &vs->A));
  PetscCall(MatSetSizes(vs->A, nf * d, nf * d, PETSC_DETERMINE, PETSC_DETERMINE));
  PetscCall(MatSetBlockSize(vs->A, d));
  PetscCall(MatSetType(vs->A, MATAIJ));
  PetscCall(MatSeqAIJSetPreallocation(vs->A, 0, dnnz));
  PetscCall(MatMPIAIJSetPreallocation(vs->A, 0, dnnz, 0, onnz));
  /* Symmetric for equal masses unless the residual depends on G_i (quadratic walls, the consistent operator). */
  PetscCall(MatSetOption(vs->A, MAT_SYMMETRIC, HbsphViscousOperatorSymmetric(sim)));
  PetscCall(MatSetOption(vs->A, MAT_SYMMETRY_ETERNAL, PETSC_FALSE));
  PetscCall(PetscFree2(dnnz, onnz));

  /* The preset sets types in code; SNESSetFromOptions lets any -snes_/-ksp_/-pc_ option override them. */
  PetscCall(SNESCreate(sim->comm, &vs->snes));
  PetscCall(SNESSetFunction(vs->snes, NULL, FormFunction, vs));
  PetscCall(SNESSetJacobian(vs->snes, vs->A, vs->A, FormJacobian, vs));
  {
    SNESLineSearch ls;
    KSP            ksp;
    PC             pc;
    PetscCall(SNESGetLineSearch(vs->snes, &ls));
    PetscCall(SNESGetKSP(vs->snes, &ksp));
    PetscCall(KSPGetPC(ksp, &pc));
    /* rtol 1e-5: at -ny 21 the error at t = 0.3 equals that of rtol 1e-8 to five digits, in half the time */
    PetscCall(SNESSetTolerances(vs->snes, 1e-14 * PetscMax(sim->scene.u_ref, 1e-3) * PetscSqrtReal((PetscReal)PetscMax(sim->n_fluid_global, 1)), 1e-5, 1e-12, 100, 100000));
    switch (sim->visc_preset) {
    case HBSPH_VISC_SOLVER_FIXEDPOINT:
      PetscCall(SNESSetType(vs->snes, SNESNRICHARDSON));
      PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBASIC));
      PetscCall(SNESLineSearchSetDamping(ls, 1.0));
      PetscCall(SNESSetTolerances(vs->snes, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT, 1000, 100000));
      break;
    case HBSPH_VISC_SOLVER_JACOBI:
      PetscCall(SNESSetType(vs->snes, SNESNEWTONLS));
      PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBASIC));
      PetscCall(KSPSetType(ksp, KSPPREONLY));
      PetscCall(PCSetType(pc, PCJACOBI));
      PetscCall(SNESSetTolerances(vs->snes, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT, 1000, 100000));
      break;
    case HBSPH_VISC_SOLVER_PICARD:
      PetscCall(SNESSetType(vs->snes, SNESNEWTONLS));
      PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBASIC));
      PetscCall(KSPSetType(ksp, HbsphViscousOperatorSymmetric(sim) ? KSPCG : KSPGMRES));
      PetscCall(PCSetType(pc, PCGAMG));
      break;
    case HBSPH_VISC_SOLVER_NEWTON:
      PetscCall(SNESSetType(vs->snes, SNESNEWTONLS));
      PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBT));
      PetscCall(SNESSetUseMatrixFree(vs->snes, PETSC_TRUE, PETSC_FALSE));
      PetscCall(KSPSetType(ksp, KSPGMRES));
      PetscCall(PCSetType(pc, PCGAMG));
      /* GAMG's fine-level smoother on the Picard matrix, not the matrix-free operator: with Amat every
         smoothing sweep costs residual evaluations (measured: 105 instead of 33 per step at -ny 21). */
      PetscCall(PCSetUseAmat(pc, PETSC_FALSE));
      /* Inexact Newton: GMRES to 1e-3 and the Picard matrix and its AMG built once per time step (lag 2:
         the solve takes about 2 iterations). Measured at -ny 21 to steady state, 1 rank: the same error to
         9 digits, 2.11 instead of 2.00 Newton and 12.1 instead of 19.5 GMRES iterations per step, 17.3
         instead of 24.5 residuals per step, 30% less wall time (-snes_ksp_ew: 6.4 Newton its, slower).
         The loose inner tolerance costs Newton iterations as the resolution grows: at -ny 81 (2 ranks)
         -ksp_rtol 1e-5 with the lag takes 160 s and 2.00 its/step against 230 s and 2.96 (README). */
      PetscCall(KSPSetTolerances(ksp, 1e-3, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT));
      PetscCall(SNESSetLagJacobian(vs->snes, 2));
      PetscCall(SNESSetLagPreconditioner(vs->snes, 2));
      break;
    }
  }
  PetscCall(SNESSetFromOptions(vs->snes));
  sim->lists_changed = PETSC_FALSE;
  vs->have_first     = PETSC_FALSE;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverCreate(HbsphSim sim, HbsphViscousSolver *vs)
{
  PetscFunctionBeginUser;
  PetscCall(PetscNew(vs));
  (*vs)->sim = sim;
  PetscOptionsBegin(sim->comm, NULL, "Implicit viscous step", "hbsph");
  (*vs)->predictor = PETSC_TRUE;
  PetscCall(PetscOptionsBool("-visc_predictor", "Start the nonlinear solve from the extrapolation of the last two steps (else from u*)", "", (*vs)->predictor, &(*vs)->predictor, NULL));
  PetscOptionsEnd();
  PetscCall(SetUpLayout(*vs)); /* so that -help lists the SNES options and bad solver options fail before the run */
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverDestroy(HbsphViscousSolver *vs)
{
  PetscFunctionBeginUser;
  if (!*vs) PetscFunctionReturn(0);
  PetscCall(SNESDestroy(&(*vs)->snes));
  PetscCall(MatDestroy(&(*vs)->A));
  PetscCall(VecDestroy(&(*vs)->U));
  PetscCall(VecDestroy(&(*vs)->B));
  PetscCall(PetscFree2((*vs)->u_first, (*vs)->rho_first));
  PetscCall(PetscFree(*vs));
  PetscFunctionReturn(0);
}

/* Vectors and matrix for the current layout, the right-hand side b and the initial guess, from u* in
   P->u (its shear rate and viscosity current). */
PetscErrorCode HbsphViscousSolverPrepare(HbsphViscousSolver vs)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  d   = P->dim;
  PetscScalar    *b, *u;

  PetscFunctionBeginUser;
  if (sim->lists_changed || !vs->snes) PetscCall(SetUpLayout(vs));
  if (sim->theta < 1.0) PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  PetscCall(VecGetArray(vs->B, &b));
  PetscCall(VecGetArray(vs->U, &u));
  {
    /* Initial guess: u* (no predictor), or the extrapolation u^n + (dt/dt_prev)(u^n - u^{n-1}), which is
       O(dt^2) from u^{n+1} on a smooth transient where u* is O(dt) away. */
    const PetscBool extrapolate = (PetscBool)(vs->predictor && sim->dt_prev > 0.0);
    const PetscReal ratio       = extrapolate ? sim->dt / sim->dt_prev : 0.0;
    for (PetscInt i = 0; i < P->n_fluid * d; i++) {
      b[i] = P->u[i] + (sim->theta < 1.0 ? (1.0 - sim->theta) * sim->dt * P->av[i] : 0.0);
      u[i] = extrapolate ? P->uold[i] + ratio * P->du[i] : P->u[i];
    }
  }
  PetscCall(VecRestoreArray(vs->U, &u));
  PetscCall(VecRestoreArray(vs->B, &b));
  PetscFunctionReturn(0);
}

/* Solve for u^{n+1} from u* (in P->u, its shear rate and viscosity current); the result goes to P->u. */
PetscErrorCode HbsphViscousSolverSolve(HbsphViscousSolver vs, PetscBool *converged)
{
  HbsphSim            sim = vs->sim;
  HbsphParticles     *P   = sim->P;
  PetscInt            its, lits;
  SNESConvergedReason reason;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_SOLVE, 0, 0, 0, 0));
  PetscCall(HbsphViscousSolverPrepare(vs));
  PetscCall(SNESSolve(vs->snes, NULL, vs->U));
  PetscCall(SNESGetConvergedReason(vs->snes, &reason));
  PetscCall(SNESGetIterationNumber(vs->snes, &its));
  PetscCall(SNESGetLinearSolveIterations(vs->snes, &lits));
  sim->snes_its += its;
  sim->ksp_its += lits;
  sim->solves++;
  *converged = reason > 0 ? PETSC_TRUE : PETSC_FALSE;
  if (*converged) {
    const PetscScalar *x;
    PetscCall(VecGetArrayRead(vs->U, &x));
    PetscCall(PetscArraycpy(P->u, x, P->n_fluid * P->dim));
    PetscCall(VecRestoreArrayRead(vs->U, &x));
  } else PetscCall(PetscInfo(vs->snes, "Viscous SNES diverged: %s\n", SNESConvergedReasons[reason]));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_SOLVE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetObjects(HbsphViscousSolver vs, SNES *snes, Vec *U, Vec *B, Mat *A)
{
  PetscFunctionBeginUser;
  if (snes) *snes = vs->snes;
  if (U) *U = vs->U;
  if (B) *B = vs->B;
  if (A) *A = vs->A;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetSNESType(HbsphViscousSolver vs, SNESType *type)
{
  PetscFunctionBeginUser;
  PetscCall(SNESGetType(vs->snes, type));
  PetscFunctionReturn(0);
}

/* The state of the first Picard matrix of the current layout (for a checkpoint): *have is false if no
   Jacobian has been formed in it (or the preset forms none). u: owned fluid velocities (n_fluid * dim),
   rho: owned densities (n_owned). */
PetscErrorCode HbsphViscousSolverGetFirst(HbsphViscousSolver vs, PetscBool *have, const PetscReal **u, const PetscReal **rho, PetscReal *dt)
{
  PetscFunctionBeginUser;
  *have = vs->have_first;
  *u    = vs->u_first;
  *rho  = vs->rho_first;
  *dt   = vs->dt_first;
  PetscFunctionReturn(0);
}

/* Set the preconditioner up as the uninterrupted run did for this layout: the Picard matrix at the state of
   its first Jacobian (velocities u, densities rho, step dt, from a checkpoint; positions: those of the
   layout's neighbour-list build, P->xref, which did not move before that solve), then KSPSetUp, exactly
   as the first solve of the layout did; the particles' fields are put back. Collective. */
PetscErrorCode HbsphViscousSolverPrime(HbsphViscousSolver vs, const PetscReal *u, const PetscReal *rho, PetscReal dt)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  d = P->dim, n = P->n_owned + P->n_ghost;
  PetscReal      *su, *srho, *svol, *smu, *sgd, *sx, sdt = sim->dt;
  PetscScalar    *a;
  Vec             U;
  Mat             J, Pm;
  KSP             ksp;

  PetscFunctionBeginUser;
  if (sim->lists_changed || !vs->snes) PetscCall(SetUpLayout(vs));
  PetscCall(PetscMalloc5(n * d + 1, &su, n + 1, &srho, n + 1, &svol, n + 1, &smu, n + 1, &sgd));
  PetscCall(PetscArraycpy(su, P->u, n * d));
  PetscCall(PetscArraycpy(srho, P->rho, n));
  PetscCall(PetscArraycpy(svol, P->vol, n));
  PetscCall(PetscArraycpy(smu, P->mu, n));
  PetscCall(PetscArraycpy(sgd, P->gd, n));
  PetscCall(PetscMalloc1(P->n_owned * d + 1, &sx));
  PetscCall(PetscArraycpy(sx, P->x, P->n_owned * d));

  PetscCall(PetscArraycpy(P->x, P->xref, P->n_owned * d));
  PetscCall(HbsphHaloUpdatePositions(sim->D, P));
  PetscCall(HbsphNeighboursUpdateKernel(sim->N, P, &sim->kernel));
  PetscCall(HbsphUpdateWallGeometry(sim));
  PetscCall(PetscArraycpy(P->rho, rho, P->n_owned));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->rho, 1));
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  sim->dt = dt;
  PetscCall(VecDuplicate(vs->U, &U));
  PetscCall(VecGetArray(U, &a));
  PetscCall(PetscArraycpy(a, u, P->n_fluid * d));
  PetscCall(VecRestoreArray(U, &a));
  PetscCall(RecordFirst(vs, U));
  PetscCall(LoadVelocity(vs, U));
  PetscCall(AssemblePicard(vs, vs->A));
  PetscCall(VecDestroy(&U));
  PetscCall(SNESSetSolution(vs->snes, vs->U)); /* SNESSolve sets the same vector */
  PetscCall(SNESSetUp(vs->snes));
  PetscCall(SNESGetJacobian(vs->snes, &J, &Pm, NULL, NULL));
  PetscCall(SNESGetKSP(vs->snes, &ksp));
  PetscCall(KSPSetOperators(ksp, J, Pm));
  PetscCall(KSPSetUp(ksp));

  PetscCall(PetscArraycpy(P->u, su, n * d));
  PetscCall(PetscArraycpy(P->rho, srho, n));
  PetscCall(PetscArraycpy(P->vol, svol, n));
  PetscCall(PetscArraycpy(P->mu, smu, n));
  PetscCall(PetscArraycpy(P->gd, sgd, n));
  PetscCall(PetscFree5(su, srho, svol, smu, sgd));
  PetscCall(PetscArraycpy(P->x, sx, P->n_owned * d));
  PetscCall(PetscFree(sx));
  PetscCall(HbsphHaloUpdatePositions(sim->D, P));
  PetscCall(HbsphNeighboursUpdateKernel(sim->N, P, &sim->kernel));
  PetscCall(HbsphUpdateWallGeometry(sim));
  sim->dt = sdt;
  PetscFunctionReturn(0);
}
