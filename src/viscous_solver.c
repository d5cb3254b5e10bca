/* The implicit viscous step as one SNES, PHYSICS.md "Viscous step". For the owned fluid velocities u,
     F_i(u) = w_i [ u_i - b_i - theta dt a_v,i(u) ],   b = u* + (1 - theta) dt a_v(u*),   w_i = rho_i / rho0,
   where mu_eff in a_v depends on u through the shear rate. The weight w_i makes the Picard matrix
     A(u) = diag(w) - theta dt diag(w) L(mu(u)),   F(u) = A(u) u - diag(w) b,
   exactly symmetric for equal masses (w_i K_ij = w_j K_ji), so CG with AMG applies; at rho = rho0 the
   weight is 1 and nrichardson with damping 1 is the paper's fixed point u <- u* + dt [...].
   A acts on each velocity component alike: it is assembled once as a scalar matrix As and applied as
   As (x) I_d (src/viscous_jacobian.c); the preconditioner of every preset but the fixed point is a shell
   that applies one scalar solve (prefix -scalar_: -scalar_pc_type gamg, hypre, jacobi, ...) to each
   component, so the AMG hierarchy is built on As. Newton's method uses A as the Jacobian (Picard), the exact
   Jacobian A + C S diag(d mu/d gd) E kept factored (newton), A as the preconditioner of the matrix-free
   Jacobian (jfnk, -snes_mf_operator), Picard steps as the nonlinear preconditioner of Anderson or NGMRES
   acceleration, or only A's diagonal (a nonlinear Jacobi sweep). The operator options of issue 14
   (docs/OPERATORS.md; any set but the paper's) have their Picard matrix (not symmetric with quadratic walls
   or the consistent operator: GMRES then where the paper's take CG) and, with the pair shear rate, an exact
   Jacobian of their own, applied as a product (viscous_jacobian.c; the newton preset's default). Without
   one (-shear_gradient deconvolved, -shear_rate particle) the newton preset differences the residual
   (-visc_jacobian mf, -snes_mf_operator), the Picard matrix the preconditioner's operator. */
#include <petscdmshell.h>
#include <hbsph/viscous_terms.h>
#include <hbsph/errors.h>

const char *const HbsphViscSolverPresets[] = {"fixedpoint", "jacobi", "picard", "newton", "jfnk", "anderson", "ngmres", "HbsphViscSolverPreset", "HBSPH_VISC_SOLVER_", NULL};
const char *const HbsphViscJacobianTypes[] = {"picard", "exact", "assembled", "mf", "HbsphViscJacobianType", "HBSPH_VISC_JACOBIAN_", NULL};

struct _n_HbsphViscousSolver {
  HbsphSim              sim;
  SNES                  snes;
  Vec                   U, B;
  HbsphViscousJacobian  jac;
  HbsphViscJacobianType jtype;
  Mat                   J;          /* the Jacobian SNES sees (A, a shell of the factored exact Jacobian, or its assembly) */
  Mat                   Jp;         /* the Picard operator: A, or with free-slip walls the shell A + N (HbsphViscousJacobianSlipMultAdd) */
  KSP                   ksps;       /* the scalar solve applied to each component (prefix -scalar_) */
  Vec                   xs, ys;     /* one component */
  PetscReal            *G;          /* velocity gradients of the velocity in P */
  PetscInt              capG;
  PetscBool             loaded;     /* P->u (with halo, shear rates, viscosities, G) is the last vector loaded */
  PetscBool             recorded;   /* ... and the residual there recorded its pair terms (-visc_pair_record) */
  PetscBool             predictor;  /* extrapolated initial guess */
  Vec                   U0;         /* the initial guess of the step */
  PetscBool             rtol_change; /* -visc_rtol_change: -snes_rtol also relative to change_norm */
  PetscBool             pair_record; /* -visc_pair_record: the exact assembly reads the last residual's pair terms */
  PetscReal             change_norm; /* ||w (U0 - B)||: the initial guess's change, in the residual's weights */
  PetscInt              stag_its;    /* -visc_stagnation_its: a solve fails after this many iterations in a row (0: no test) ... */
  PetscReal             stag_ratio;  /* ... each of which left ||F|| above this fraction of the last */
  PetscBool             stag_on;     /* the test applies to the present solve (the first of a step) */
  PetscInt              stag_count;  /* such iterations in a row in the present solve */
  PetscReal             stag_fnorm;  /* ||F|| of the last iteration */
  PetscBool             continuation;
  PetscReal             cont_gamma0, cont_factor;
  PetscInt              picard_fallback; /* Picard iterations after a failed Newton solve (0: none) */
  /* reuse of the scalar preconditioner across time steps */
  PetscInt  pc_max_age;     /* steps a scalar preconditioner is kept (0: rebuilt whenever SNES asks) */
  PetscReal pc_rebuild_its; /* ... while the linear solves take at most this many iterations on average */
  PetscInt  pc_step;        /* step at which it was built */
  PetscBool pc_valid, pc_weak;
  PetscBool sor_retried;  /* the solve that made the switch was repeated */
  PetscBool sor_smoother; /* the scalar AMG's level smoothers were switched to SOR after a failed linear solve */
  PetscBool sor_options;  /* ... through options this solver set (SetSORSmootherOptions), taken back when it is destroyed */
  /* What the scalar preconditioner was built from (for a bitwise restart, HbsphViscousSolverSetState): the
     set-up that made the AMG hierarchy (GAMG keeps its interpolation for later set-ups,
     -scalar_pc_gamg_reuse_interpolation, default true) and, when it is kept across steps, the latest one. */
  HbsphViscousSetup first, last;
  PetscBool         exact_assembly; /* As was last assembled with the exact Jacobian (its rounding is that pass's) */
  HbsphViscousWork  work;
};

/* Keep the state of the particles that a scalar preconditioner set-up is built from (HbsphViscousSetup). */
static PetscErrorCode RecordSetup(HbsphViscousSolver vs, HbsphViscousSetup *rec)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  n = P->n_owned, d = P->dim;

  PetscFunctionBeginUser;
  if (!rec->x || n > rec->n) {
    PetscCall(PetscFree4(rec->x, rec->u, rec->rho, rec->vol));
    PetscCall(PetscMalloc4(n * d + 1, &rec->x, n * d + 1, &rec->u, n + 1, &rec->rho, n + 1, &rec->vol));
  }
  rec->n = n;
  PetscCall(PetscArraycpy(rec->x, P->x, n * d));
  PetscCall(PetscArraycpy(rec->u, P->u, n * d));
  PetscCall(PetscArraycpy(rec->rho, P->rho, n));
  PetscCall(PetscArraycpy(rec->vol, P->vol, n));
  rec->dt     = sim->dt;
  rec->gamma0 = sim->rheo.gamma0;
  rec->m      = sim->rheo.m;
  rec->exact  = vs->exact_assembly;
  rec->have   = PETSC_TRUE;
  PetscFunctionReturn(0);
}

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
  PetscCall(HbsphComputeShearRate(sim, sim->P->u, vs->G));
  vs->loaded   = PETSC_TRUE;
  vs->recorded = PETSC_FALSE;
  PetscFunctionReturn(0);
}

/* The Jacobian is mostly asked for at the point of the last residual: then P already holds that velocity
   with its halo, shear rates, viscosities and gradients. Collective: every rank must agree. */
static PetscErrorCode LoadVelocityIfChanged(HbsphViscousSolver vs, Vec U)
{
  HbsphSim           sim = vs->sim;
  const PetscScalar *u;
  PetscInt           n;
  int                same, all;

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(U, &n));
  PetscCall(VecGetArrayRead(U, &u));
  same = vs->loaded && (n == 0 || !memcmp(u, sim->P->u, (size_t)n * sizeof(PetscScalar)));
  PetscCall(VecRestoreArrayRead(U, &u));
  PetscCall(MPIU_Allreduce(&same, &all, 1, MPI_INT, MPI_LAND, sim->comm));
  if (!all) PetscCall(LoadVelocity(vs, U));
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
  vs->work.residuals++;
  PetscCall(LoadVelocity(vs, U));
  {
    PetscReal *rc, *rgq; /* the pair terms, for an exact assembly at this point (FormJacobian) */
    PetscCall(HbsphViscousJacobianGetRecordArrays(vs->jac, &rc, &rgq));
    PetscCall(HbsphComputeViscousAccelerationRecord(sim, P->u, P->av, rc, rgq));
    vs->recorded = (PetscBool)(rc != NULL);
  }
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

/* a new state for the shell of the factored Jacobian, whose factors changed */
static PetscErrorCode BumpState(Mat M)
{
  PetscFunctionBeginUser;
  PetscCall(MatAssemblyBegin(M, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(M, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(0);
}

static PetscErrorCode FormJacobian(SNES snes, Vec U, Mat J, Mat Pmat, void *ctx)
{
  HbsphViscousSolver vs = (HbsphViscousSolver)ctx;

  PetscFunctionBeginUser;
  PetscCall(LoadVelocityIfChanged(vs, U));
  vs->work.assemblies++;
  vs->exact_assembly = (PetscBool)(J == vs->J && (vs->jtype == HBSPH_VISC_JACOBIAN_EXACT || vs->jtype == HBSPH_VISC_JACOBIAN_ASSEMBLED));
  if (vs->exact_assembly) {
    /* at the last residual's point (loaded and not changed since: every change of the state clears loaded) */
    const PetscBool from_record = (PetscBool)(vs->loaded && vs->recorded);
    PetscCall(HbsphViscousJacobianAssembleExact(vs->jac, vs->G, from_record)); /* with the Picard matrix */
    if (from_record) vs->work.assemblies_from_record++;
    if (vs->jtype == HBSPH_VISC_JACOBIAN_ASSEMBLED) {
      Mat Jnew;
      PetscCall(HbsphViscousJacobianGetAssembled(vs->jac, &Jnew));
      PetscCall(MatHeaderReplace(vs->J, &Jnew));
    } else PetscCall(BumpState(vs->J));
  } else {
    PetscCall(HbsphViscousJacobianAssemblePicard(vs->jac));
    if (J != Pmat) { /* the matrix-free operator of -snes_mf_operator */
      PetscCall(MatAssemblyBegin(J, MAT_FINAL_ASSEMBLY));
      PetscCall(MatAssemblyEnd(J, MAT_FINAL_ASSEMBLY));
    }
  }
  PetscFunctionReturn(0);
}

/* The Picard operator with free-slip walls: (As (x) I) x + N x (their normal pair terms, not scalar; the
   component preconditioner stays the scalar solve on As) */
static PetscErrorCode PicardShellMult(Mat J, Vec x, Vec y)
{
  HbsphViscousSolver vs;
  Mat                A;

  PetscFunctionBeginUser;
  PetscCall(MatShellGetContext(J, &vs));
  PetscCall(HbsphViscousJacobianGetPicard(vs->jac, NULL, &A));
  PetscCall(MatMult(A, x, y));
  PetscCall(HbsphViscousJacobianSlipMultAdd(vs->jac, x, y));
  PetscFunctionReturn(0);
}

static PetscErrorCode JacobianShellMult(Mat J, Vec x, Vec y)
{
  HbsphViscousSolver vs;

  PetscFunctionBeginUser;
  PetscCall(MatShellGetContext(J, &vs));
  PetscCall(HbsphViscousJacobianMult(vs->jac, x, y));
  PetscFunctionReturn(0);
}

/* The scalar solve, with the preset's types and the -scalar_ options. */
static PetscErrorCode CreateScalarKSP(HbsphViscousSolver vs)
{
  HbsphSim sim = vs->sim;
  PC       pcs;
  Mat      As;

  PetscFunctionBeginUser;
  PetscCall(KSPDestroy(&vs->ksps));
  PetscCall(KSPCreate(sim->comm, &vs->ksps));
  PetscCall(KSPSetOptionsPrefix(vs->ksps, "scalar_"));
  PetscCall(KSPSetType(vs->ksps, KSPPREONLY));
  PetscCall(KSPGetPC(vs->ksps, &pcs));
  PetscCall(PCSetType(pcs, sim->visc_preset == HBSPH_VISC_SOLVER_JACOBI ? PCJACOBI : PCGAMG));
  PetscCall(KSPSetFromOptions(vs->ksps));
  PetscCall(HbsphViscousJacobianGetPicard(vs->jac, &As, NULL));
  if (!vs->xs) PetscCall(MatCreateVecs(As, &vs->xs, &vs->ys));
  vs->first.have = vs->last.have = PETSC_FALSE; /* a new preconditioner object: nothing built yet */
  PetscFunctionReturn(0);
}

/* The component preconditioner: the scalar solve on As applied to each velocity component. Its set-up
   builds the scalar preconditioner anew unless the one built at step pc_step may still serve
   (-visc_pc_max_age, -visc_pc_rebuild_its). */
static PetscErrorCode ComponentPCSetUp(PC pc)
{
  HbsphViscousSolver vs;
  HbsphSim           sim;
  Mat                As;
  PetscBool          keep;

  PetscFunctionBeginUser;
  PetscCall(PCShellGetContext(pc, &vs));
  sim = vs->sim;
  PetscCall(HbsphViscousJacobianGetPicard(vs->jac, &As, NULL));
  keep = (PetscBool)(vs->pc_valid && vs->pc_max_age > 0 && sim->step - vs->pc_step < vs->pc_max_age && !vs->pc_weak);
  if (!vs->ksps) PetscCall(CreateScalarKSP(vs)); /* a new layout: a new preconditioner object */
  if (!keep) {
    /* the first set-up of a layout builds the AMG hierarchy; later ones on the same layout keep GAMG's
       interpolation and recompute the coarse operators (-scalar_pc_gamg_reuse_interpolation, default).
       Between set-ups the scalar preconditioner stays as built, although As's values change under it (the
       SNES lag, -visc_pc_max_age): only this function rebuilds it. */
    PetscCall(KSPSetOperators(vs->ksps, As, As));
    PetscCall(KSPSetReusePreconditioner(vs->ksps, PETSC_FALSE));
    PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_PCSETUP, 0, 0, 0, 0));
    PetscCall(KSPSetUp(vs->ksps));
    PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_PCSETUP, 0, 0, 0, 0));
    PetscCall(KSPSetReusePreconditioner(vs->ksps, PETSC_TRUE));
    /* the hierarchy's set-up, and the latest one only if it can outlive the step */
    if (!vs->first.have) PetscCall(RecordSetup(vs, &vs->first));
    else if (vs->pc_max_age > 0) PetscCall(RecordSetup(vs, &vs->last));
    vs->work.pc_setups++;
    vs->pc_valid = PETSC_TRUE;
    vs->pc_weak  = PETSC_FALSE;
    vs->pc_step  = sim->step;
  }
  PetscFunctionReturn(0);
}

/* One component at a time: with KSPPREONLY the scalar preconditioner is applied directly (the KSP around it
   only adds bookkeeping: measured 3e5 instructions per call at 468 unknowns). The block variant
   (KSPMatSolve on the n x d dense matrix of all components) is no faster for a factorisation and twice
   slower for GAMG, whose PCMatApply builds dense products level by level. */
static PetscErrorCode ComponentPCApply(PC pc, Vec x, Vec y)
{
  HbsphViscousSolver vs;
  PetscBool          preonly;
  PC                 pcs;

  PetscFunctionBeginUser;
  PetscCall(PCShellGetContext(pc, &vs));
  PetscCall(PetscObjectTypeCompare((PetscObject)vs->ksps, KSPPREONLY, &preonly));
  PetscCall(KSPGetPC(vs->ksps, &pcs));
  for (PetscInt k = 0; k < vs->sim->dim; k++) {
    PetscCall(VecStrideGather(x, k, vs->xs, INSERT_VALUES));
    if (preonly) PetscCall(PCApply(pcs, vs->xs, vs->ys));
    else PetscCall(KSPSolve(vs->ksps, vs->xs, vs->ys));
    PetscCall(VecStrideScatter(vs->ys, k, y, INSERT_VALUES));
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode ComponentPCView(PC pc, PetscViewer viewer)
{
  HbsphViscousSolver vs;

  PetscFunctionBeginUser;
  PetscCall(PCShellGetContext(pc, &vs));
  PetscCall(PetscViewerASCIIPrintf(viewer, "the scalar solve below on each of the %" PetscInt_FMT " velocity components (-scalar_ options)\n", vs->sim->dim));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  if (vs->ksps) PetscCall(KSPView(vs->ksps, viewer));
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(0);
}

static PetscErrorCode SetComponentPC(HbsphViscousSolver vs, KSP ksp)
{
  PC pc;

  PetscFunctionBeginUser;
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(PCSetType(pc, PCSHELL));
  PetscCall(PCShellSetContext(pc, vs));
  PetscCall(PCShellSetSetUp(pc, ComponentPCSetUp));
  PetscCall(PCShellSetApply(pc, ComponentPCApply));
  PetscCall(PCShellSetView(pc, ComponentPCView));
  PetscCall(PCShellSetName(pc, "hbsph component preconditioner"));
  PetscFunctionReturn(0);
}

/* -visc_rtol_change: SNES's default test, and converged also when ||F|| <= rtol ||w (u0 - B)||, the initial
   guess's change from the right-hand side B (u* at theta = 1). F(B) = -theta dt w a_v(B) is about the
   step's viscous change, and u0 - B has its size at no cost. SNES's own rtol ||F(u0)|| asks a predictor
   that is already close (the extrapolation of the last two steps) for rtol of its own small residual, far
   below rtol of the step's change. At 21 rows, steps 370-400: ||F(u0)|| = 5.6e-5 with the predictor and
   ||F(u*)|| = 0.118 without it; one Newton iteration gives 2.2e-7 (1.9e-6 of the change), the second
   7.5e-12, which SNES's test waited for. At steady state the change stays theta dt |a_v|, the body
   force's share of the step, so the bound does not fade.
   -visc_stagnation_its: also failed (DIVERGED_LOCAL_MIN) after stag_its iterations in a row that each left
   ||F|| above stag_ratio of the last, so that the continuation in the regularisation takes over at once.
   At 41 rows and gd0 = 1e-8 the full Newton step raises ||F|| 3.4-fold (the viscosity's jump by tau0/gd0
   across gd0 makes the linear model wrong a step off its point) and the bt line search's short steps then
   take ||F|| from 1.5773e-5 to 1.5771e-5 in ten iterations, on to -snes_max_it 100, where the continuation
   converges in about 30. The ratio 0.999: the continuation's stage at gd0 = 1e-5 there lowers ||F|| by
   1.0% per iteration for six iterations before Newton's fast convergence (0.9 stopped it, and 15 of 20
   steps went on to the Picard fall-back). Only the first solve of a step is tested: the continuation's
   stages at 11 rows creep by 1e-4 of ||F|| per iteration for a few iterations and then converge at once
   (the yielded set settles), where the test sent them to the Picard fall-back and cut dt once in 400
   steps. */
static PetscErrorCode ConvergedStep(SNES snes, PetscInt it, PetscReal xnorm, PetscReal snorm, PetscReal fnorm, SNESConvergedReason *reason, void *ctx)
{
  HbsphViscousSolver vs = (HbsphViscousSolver)ctx;
  PetscReal          atol, rtol, stol;
  PetscInt           maxit, maxf;

  PetscFunctionBeginUser;
  PetscCall(SNESConvergedDefault(snes, it, xnorm, snorm, fnorm, reason, NULL));
  if (*reason != SNES_CONVERGED_ITERATING) PetscFunctionReturn(0);
  if (vs->rtol_change) {
    PetscBool force = PETSC_FALSE;
    if (it == 0) PetscCall(SNESGetForceIteration(snes, &force)); /* as SNESConvergedDefault: no convergence before one iteration */
    PetscCall(SNESGetTolerances(snes, &atol, &rtol, &stol, &maxit, &maxf));
    if (!force && fnorm <= rtol * vs->change_norm) {
      PetscCall(PetscInfo(snes, "Converged: ||F|| %g <= rtol %g times the initial guess's change %g\n", (double)fnorm, (double)rtol, (double)vs->change_norm));
      *reason = SNES_CONVERGED_FNORM_RELATIVE;
      PetscFunctionReturn(0);
    }
  }
  if (it == 0) vs->stag_count = 0;
  else if (vs->stag_on) {
    vs->stag_count = fnorm > vs->stag_ratio * vs->stag_fnorm ? vs->stag_count + 1 : 0;
    if (vs->stag_count >= vs->stag_its) {
      /* DIVERGED_LOCAL_MIN is also SNES's own reason for a small ||J^T F||: the info line tells them apart */
      PetscCall(PetscInfo(snes, "Stagnated (-visc_stagnation_its): %" PetscInt_FMT " iterations in a row each left ||F|| above %g of the last (now %g)\n", vs->stag_count, (double)vs->stag_ratio, (double)fnorm));
      vs->work.stagnations++;
      *reason = SNES_DIVERGED_LOCAL_MIN;
      PetscFunctionReturn(0);
    }
  }
  vs->stag_fnorm = fnorm;
  PetscFunctionReturn(0);
}

/* The types of the preset, set in code before SNESSetFromOptions, so that any -snes_/-ksp_/-pc_ option
   overrides them. */
static PetscErrorCode ApplyPreset(HbsphViscousSolver vs)
{
  HbsphSim        sim    = vs->sim;
  const PetscBool linear = (PetscBool)(sim->visc_preset == HBSPH_VISC_SOLVER_FIXEDPOINT || sim->visc_preset == HBSPH_VISC_SOLVER_JACOBI || sim->visc_preset == HBSPH_VISC_SOLVER_PICARD);
  SNESLineSearch  ls;
  KSP             ksp;

  PetscFunctionBeginUser;
  PetscCall(SNESGetLineSearch(vs->snes, &ls));
  PetscCall(SNESGetKSP(vs->snes, &ksp));
  /* rtol 1e-5: at -ny 21 the error at t = 0.3 equals that of rtol 1e-8 to five digits, in half the time.
     Iterations: 100 for the Newton-type presets; 1000 for those that converge linearly (the fixed points and
     Picard), the slower the nearer the Bingham limit: at -ny 21, gd0 = 1e-8 Picard takes 39 iterations per
     step on average, and 100 stopped its first solve and, after it, the continuation's last stages (94
     iterations at gd0 = 1e-7). */
  PetscCall(SNESSetTolerances(vs->snes, 1e-14 * PetscMax(sim->scene.u_ref, 1e-3) * PetscSqrtReal((PetscReal)PetscMax(sim->n_fluid_global, 1)), 1e-5, 1e-12, linear ? 1000 : 100, 100000));
  if (vs->rtol_change || vs->stag_its > 0) PetscCall(SNESSetConvergenceTest(vs->snes, ConvergedStep, vs, NULL));
  /* matrix-free differences of the residual as the Newton operator, the Picard matrix the preconditioner's */
  if (vs->jtype == HBSPH_VISC_JACOBIAN_MF) PetscCall(SNESSetUseMatrixFree(vs->snes, PETSC_TRUE, PETSC_FALSE));
  if (sim->visc_preset != HBSPH_VISC_SOLVER_FIXEDPOINT) PetscCall(SetComponentPC(vs, ksp));
  switch (sim->visc_preset) {
  case HBSPH_VISC_SOLVER_FIXEDPOINT:
    PetscCall(SNESSetType(vs->snes, SNESNRICHARDSON));
    PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBASIC));
    PetscCall(SNESLineSearchSetDamping(ls, 1.0));
    break;
  case HBSPH_VISC_SOLVER_JACOBI:
    PetscCall(SNESSetType(vs->snes, SNESNEWTONLS));
    PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBASIC));
    PetscCall(KSPSetType(ksp, KSPPREONLY));
    break;
  case HBSPH_VISC_SOLVER_PICARD:
    PetscCall(SNESSetType(vs->snes, SNESNEWTONLS));
    PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBASIC));
    PetscCall(KSPSetType(ksp, HbsphViscousOperatorSymmetric(sim) ? KSPCG : KSPGMRES));
    break;
  case HBSPH_VISC_SOLVER_NEWTON:
    PetscCall(SNESSetType(vs->snes, SNESNEWTONLS));
    PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBT));
    PetscCall(KSPSetType(ksp, KSPGMRES));
    /* GMRES to 1e-3. With SNES's own test (-visc_rtol_change 0) the operator options' exact Jacobian took
       1e-4: a tighter linear solve saved the second Newton iteration of a step (41 rows from rest to
       t = 0.4 s: 2.03 Newton / 15.7 GMRES iterations per step against 3.01 / 18.6). With the test against
       the step's change one Newton iteration mostly suffices and 1e-3 takes fewer instructions (callgrind,
       1 rank; docs/RESULTS.md): 41 rows, 40 steps from rest 228e3 per particle-step against 271e3, 40
       steps at t = 1.6 s 95.6e3 against 111e3; 81 rows to t = 0.05 s 51.4e9 against 58.2e9 in all. */
    PetscCall(KSPSetTolerances(ksp, 1e-3, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT));
    PetscCall(SNESSetLagJacobian(vs->snes, 1));
    PetscCall(SNESSetLagPreconditioner(vs->snes, 1));
    break;
  case HBSPH_VISC_SOLVER_JFNK:
    PetscCall(SNESSetType(vs->snes, SNESNEWTONLS));
    PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBT));
    PetscCall(SNESSetUseMatrixFree(vs->snes, PETSC_TRUE, PETSC_FALSE));
    PetscCall(KSPSetType(ksp, KSPGMRES));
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
  case HBSPH_VISC_SOLVER_ANDERSON:
  case HBSPH_VISC_SOLVER_NGMRES: {
    PetscCheck(vs->jtype == HBSPH_VISC_JACOBIAN_PICARD, sim->comm, PETSC_ERR_USER_INPUT, "-visc_jacobian %s has no effect with -visc_solver %s (its Picard steps take the Picard matrix): allowed picard", HbsphViscJacobianTypes[vs->jtype], HbsphViscSolverPresets[sim->visc_preset]);
    /* Picard steps (one CG solve each) as the nonlinear preconditioner of the accelerated iteration */
    SNES           npc;
    SNESLineSearch nls;
    KSP            nksp;
    PetscCall(SNESSetType(vs->snes, sim->visc_preset == HBSPH_VISC_SOLVER_ANDERSON ? SNESANDERSON : SNESNGMRES));
    PetscCall(SNESGetNPC(vs->snes, &npc));
    PetscCall(SNESSetType(npc, SNESNEWTONLS));
    /* no cap on the preconditioner's residual evaluations: its count runs on over the solves of a run, and
       PETSc's default 10,000 stopped the 11-row benchmark at step 1,897 (DIVERGED_FUNCTION_COUNT inside,
       DIVERGED_INNER outside, whatever dt) */
    PetscCall(SNESSetTolerances(npc, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT, -1));
    PetscCall(SNESGetLineSearch(npc, &nls));
    PetscCall(SNESLineSearchSetType(nls, SNESLINESEARCHBASIC));
    PetscCall(SNESGetKSP(npc, &nksp));
    PetscCall(KSPSetType(nksp, HbsphViscousOperatorSymmetric(sim) ? KSPCG : KSPGMRES));
    PetscCall(SetComponentPC(vs, nksp));
  } break;
  }
  PetscFunctionReturn(0);
}

/* Vectors and matrices for the current particle layout and neighbour lists; the SNES keeps its options. */
static PetscErrorCode SetUpLayout(HbsphViscousSolver vs)
{
  HbsphSim       sim = vs->sim;
  const PetscInt d = sim->dim, nf = sim->P->n_fluid;
  Mat            A;
  SNES           npc = NULL;
  PetscBool      has_npc;

  PetscFunctionBeginUser;
  PetscCall(SNESReset(vs->snes));
  PetscCall(SNESHasNPC(vs->snes, &has_npc));
  if (has_npc) {
    PetscCall(SNESGetNPC(vs->snes, &npc));
    PetscCall(SNESReset(npc));
  }
  PetscCall(MatDestroy(&vs->J));
  PetscCall(MatDestroy(&vs->Jp));
  PetscCall(VecDestroy(&vs->U));
  PetscCall(VecDestroy(&vs->B));
  PetscCall(VecDestroy(&vs->U0));
  PetscCall(HbsphViscousJacobianSetUp(vs->jac));
  PetscCall(HbsphViscousJacobianGetPicard(vs->jac, NULL, &A));
  PetscCall(VecCreateMPI(sim->comm, nf * d, PETSC_DETERMINE, &vs->U));
  PetscCall(VecSetBlockSize(vs->U, d));
  PetscCall(VecDuplicate(vs->U, &vs->B));
  PetscCall(VecDuplicate(vs->U, &vs->U0));
  if (nf * d * d > vs->capG) {
    PetscCall(PetscFree(vs->G));
    vs->capG = nf * d * d + (nf * d * d) / 8;
    PetscCall(PetscMalloc1(vs->capG, &vs->G));
  }
  if (sim->slip_walls) {
    PetscCall(MatCreateShell(sim->comm, nf * d, nf * d, PETSC_DETERMINE, PETSC_DETERMINE, vs, &vs->Jp));
    PetscCall(MatShellSetOperation(vs->Jp, MATOP_MULT, (void (*)(void))PicardShellMult));
  } else {
    PetscCall(PetscObjectReference((PetscObject)A));
    vs->Jp = A;
  }
  switch (vs->jtype) {
  case HBSPH_VISC_JACOBIAN_PICARD:
  case HBSPH_VISC_JACOBIAN_MF: /* the SNES's own matrix-free operator (-snes_mf_operator) replaces J */
    PetscCall(PetscObjectReference((PetscObject)vs->Jp));
    vs->J = vs->Jp;
    break;
  case HBSPH_VISC_JACOBIAN_EXACT:
    PetscCall(MatCreateShell(sim->comm, nf * d, nf * d, PETSC_DETERMINE, PETSC_DETERMINE, vs, &vs->J));
    PetscCall(MatShellSetOperation(vs->J, MATOP_MULT, (void (*)(void))JacobianShellMult));
    break;
  case HBSPH_VISC_JACOBIAN_ASSEMBLED:
    PetscCall(MatConvert(A, MATAIJ, MAT_INITIAL_MATRIX, &vs->J)); /* replaced by the assembled Jacobian at every evaluation */
    break;
  }
  {
    /* A shell DM of the new layout: SNESSetWorkVecs (Anderson, NGMRES) duplicates the DM's global vector,
       which SNESReset leaves as it was (on 2 ranks the first solve after a migration failed in VecCopy) */
    DM dm;
    PetscCall(DMShellCreate(sim->comm, &dm));
    PetscCall(DMShellSetGlobalVector(dm, vs->U));
    PetscCall(SNESSetDM(vs->snes, dm)); /* and to the nonlinear preconditioner and the KSP */
    PetscCall(DMDestroy(&dm));
  }
  PetscCall(SNESSetFunction(vs->snes, NULL, FormFunction, vs));
  PetscCall(SNESSetJacobian(vs->snes, vs->J, A, FormJacobian, vs));
  if (npc) PetscCall(SNESSetJacobian(npc, vs->Jp, A, FormJacobian, vs));
  PetscCall(VecDestroy(&vs->xs));
  PetscCall(VecDestroy(&vs->ys));
  PetscCall(KSPDestroy(&vs->ksps));
  vs->pc_valid       = PETSC_FALSE;
  vs->loaded         = PETSC_FALSE;
  sim->lists_changed = PETSC_FALSE;
  PetscFunctionReturn(0);
}

/* Build the scalar solve once on a stand-in Picard matrix (unit viscosity, a convective time step), so that
   every option of its sub-objects (-scalar_sub_, -scalar_mg_levels_, ...) is read, listed by -help, and a
   misspelled one refused, before the run; the run builds its own from scratch. */
static PetscErrorCode ProbeScalarSolver(HbsphViscousSolver vs)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;
  const PetscReal dt  = sim->dt;
  PetscReal      *mu;
  Mat             As;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(P->n_owned + P->n_ghost, &mu));
  PetscCall(PetscArraycpy(mu, P->mu, P->n_owned + P->n_ghost));
  if (!HbsphOperatorsArePaper(sim)) {
    /* the operator options' matrix reads the per-step geometry and the gradients (the pair viscosities:
       those of the start's velocity); all are made anew by every step */
    HbsphParticlesComputeVolumes(P, PETSC_FALSE);
    PetscCall(HbsphUpdateOperatorGeometry(sim));
    PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  }
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) P->mu[i] = 1.0;
  sim->dt = sim->cfl * sim->h / sim->eos.c0;
  PetscCall(HbsphViscousJacobianAssemblePicard(vs->jac));
  PetscCall(HbsphViscousJacobianGetPicard(vs->jac, &As, NULL));
  PetscCall(CreateScalarKSP(vs));
  PetscCall(KSPSetOperators(vs->ksps, As, As));
  PetscCall(KSPSetUp(vs->ksps));
  PetscCall(KSPDestroy(&vs->ksps));
  sim->dt = dt;
  PetscCall(PetscArraycpy(P->mu, mu, P->n_owned + P->n_ghost));
  PetscCall(PetscFree(mu));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverCreate(HbsphSim sim, HbsphViscousSolver *vs)
{
  HbsphViscousSolver v;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(vs));
  v      = *vs;
  v->sim = sim;
  PetscOptionsBegin(sim->comm, NULL, "Implicit viscous step", "hbsph");
  v->predictor = PETSC_TRUE;
  PetscCall(PetscOptionsBool("-visc_predictor", "Start the nonlinear solve from the extrapolation of the last two steps (else from u*)", "", v->predictor, &v->predictor, NULL));
  v->rtol_change = (PetscBool)(sim->visc_preset == HBSPH_VISC_SOLVER_NEWTON);
  PetscCall(PetscOptionsBool("-visc_rtol_change", "Converged also when ||F|| <= snes_rtol ||w (u0 - u*)||, the initial guess's change from u* (about the step's viscous change theta dt a_v), not only when ||F|| <= snes_rtol ||F(u0)||: a good predictor is not solved snes_rtol past its own small residual", "", v->rtol_change, &v->rtol_change, NULL));
  v->stag_its = sim->visc_preset == HBSPH_VISC_SOLVER_NEWTON ? 3 : 0;
  PetscCall(PetscOptionsInt("-visc_stagnation_its", "The first viscous solve of a step has failed (and the continuation in the regularisation or the Picard fall-back takes over) after this many iterations in a row that each left ||F|| above -visc_stagnation_ratio of the last (0: no such test; tested only where one of them applies)", "", v->stag_its, &v->stag_its, NULL));
  PetscCheck(v->stag_its >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_stagnation_its %" PetscInt_FMT " is out of range: allowed >= 0", v->stag_its);
  v->stag_ratio = 0.999;
  PetscCall(PetscOptionsReal("-visc_stagnation_ratio", "With -visc_stagnation_its: the fraction of the last ||F|| above which an iteration counts as without progress", "", v->stag_ratio, &v->stag_ratio, NULL));
  PetscCheck(v->stag_ratio > 0.0 && v->stag_ratio < 1.0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_stagnation_ratio %g is out of range: allowed (0, 1)", (double)v->stag_ratio);
  /* newton: the exact Jacobian where its pieces exist (HbsphOperatorsHaveExactJacobian), else matrix-free
     differences of the residual; both with the Picard matrix as the preconditioner's operator */
  v->jtype = HBSPH_VISC_JACOBIAN_PICARD;
  if (sim->visc_preset == HBSPH_VISC_SOLVER_NEWTON) v->jtype = HbsphOperatorsHaveExactJacobian(sim) ? HBSPH_VISC_JACOBIAN_EXACT : HBSPH_VISC_JACOBIAN_MF;
  PetscCall(PetscOptionsEnum("-visc_jacobian", "Jacobian (SNES's Amat) of the Newton-type presets: the Picard matrix, the exact Jacobian as a product of its pieces, the exact Jacobian assembled (two-ring stencil, the paper's operators, for -snes_test_jacobian), or matrix-free differences of the residual", "", HbsphViscJacobianTypes, (PetscEnum)v->jtype, (PetscEnum *)&v->jtype, NULL));
  PetscCheck(v->jtype != HBSPH_VISC_JACOBIAN_EXACT || HbsphOperatorsHaveExactJacobian(sim), sim->comm, PETSC_ERR_USER_INPUT, "-visc_jacobian exact needs the paper's operators or -shear_rate pair with -shear_gradient corrected|sph: allowed picard, mf");
  PetscCheck(v->jtype != HBSPH_VISC_JACOBIAN_ASSEMBLED || HbsphOperatorsArePaper(sim), sim->comm, PETSC_ERR_USER_INPUT, "-visc_jacobian assembled needs the paper's operators (-operators paper): allowed picard, mf%s", HbsphOperatorsHaveExactJacobian(sim) ? ", exact" : "");
  /* newton keeps its scalar preconditioner across steps (the Picard matrix changes slowly; a new layout, a
     failed solve or long linear solves make a new one) */
  v->pc_max_age = sim->visc_preset == HBSPH_VISC_SOLVER_NEWTON ? 50 : 0;
  PetscCall(PetscOptionsInt("-visc_pc_max_age", "Time steps a scalar preconditioner is kept before it is built anew (0: built whenever the SNES lag asks)", "", v->pc_max_age, &v->pc_max_age, NULL));
  PetscCheck(v->pc_max_age >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_pc_max_age %" PetscInt_FMT " is out of range: allowed >= 0", v->pc_max_age);
  v->pc_rebuild_its = 10.0;
  PetscCall(PetscOptionsReal("-visc_pc_rebuild_its", "With -visc_pc_max_age: build the scalar preconditioner anew after a step whose linear solves took more than this many iterations on average", "", v->pc_rebuild_its, &v->pc_rebuild_its, NULL));
  PetscCheck(v->pc_rebuild_its >= 1.0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_pc_rebuild_its %g is out of range: allowed >= 1", (double)v->pc_rebuild_its);
  v->continuation = PETSC_TRUE;
  PetscCall(PetscOptionsBool("-visc_continuation", "After a failed viscous solve, solve again through a sequence of stronger regularisations (gd0 larger, Papanastasiou m smaller) down to the model's own, before halving dt", "", v->continuation, &v->continuation, NULL));
  v->cont_gamma0 = 1e-3;
  PetscCall(PetscOptionsReal("-visc_continuation_gamma0", "The regularisation shear rate the continuation starts from", "", v->cont_gamma0, &v->cont_gamma0, NULL));
  PetscCheck(v->cont_gamma0 > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_continuation_gamma0 %g is out of range: allowed > 0", (double)v->cont_gamma0);
  v->cont_factor = 10.0;
  PetscCall(PetscOptionsReal("-visc_continuation_factor", "Ratio of the regularisation shear rates of consecutive continuation stages", "", v->cont_factor, &v->cont_factor, NULL));
  PetscCheck(v->cont_factor > 1.0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_continuation_factor %g is out of range: allowed > 1", (double)v->cont_factor);
  /* Picard after a failed Newton solve: the newton preset, whose Jacobian is the exact one or matrix-free,
     not the Picard matrix itself (-visc_jacobian picard: the fall-back would repeat the same iteration).
     The jfnk preset is left as it was (the former newton, kept for comparison). */
  {
    const PetscBool newton = (PetscBool)(sim->visc_preset == HBSPH_VISC_SOLVER_NEWTON && v->jtype != HBSPH_VISC_JACOBIAN_PICARD);
    v->picard_fallback     = newton ? 1000 : 0;
    PetscCall(PetscOptionsInt("-visc_picard_fallback", "With -visc_solver newton and a Jacobian other than the Picard matrix (-visc_jacobian exact, assembled or mf): after a failed solve and its continuation, at most this many Picard iterations from the initial guess before dt is cut (0: none)", "", v->picard_fallback, &v->picard_fallback, NULL));
    PetscCheck(v->picard_fallback >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_picard_fallback %" PetscInt_FMT " is out of range: allowed >= 0", v->picard_fallback);
    PetscCheck(v->picard_fallback == 0 || newton, sim->comm, PETSC_ERR_USER_INPUT, "-visc_picard_fallback %" PetscInt_FMT " needs -visc_solver newton with a Jacobian other than the Picard matrix: allowed 0 here", v->picard_fallback);
  }
  v->pair_record = PETSC_TRUE;
  PetscCall(PetscOptionsBool("-visc_pair_record", "With the operator options' exact Jacobian (-visc_jacobian exact): each residual keeps its pair viscosity terms (2 reals per neighbour pair), and the Jacobian assembled at its point reads them instead of evaluating the pair shear rates and the rheology again (the same values bitwise)", "", v->pair_record, &v->pair_record, NULL));
  PetscOptionsEnd();
  PetscCall(HbsphViscousJacobianCreate(sim, (PetscBool)(v->jtype == HBSPH_VISC_JACOBIAN_EXACT || v->jtype == HBSPH_VISC_JACOBIAN_ASSEMBLED), &v->jac));
  PetscCall(HbsphViscousJacobianSetRecord(v->jac, v->pair_record));
  PetscCall(HbsphViscousJacobianGetRecord(v->jac, &v->pair_record)); /* kept only where it applies */
  PetscCall(SNESCreate(sim->comm, &v->snes));
  PetscCall(ApplyPreset(v));
  /* the options before the layout's matrices: a bad one is refused before anything is assembled (and
     before the views that assembly triggers, such as -is_view, print) */
  PetscCall(SNESSetFromOptions(v->snes));
  {
    /* a test of the user's (-snes_convergence_test) replaces this one: the summary says so */
    PetscBool user_test;
    PetscCall(PetscOptionsHasName(NULL, NULL, "-snes_convergence_test", &user_test));
    if (user_test) v->rtol_change = PETSC_FALSE;
    if (user_test) v->stag_its = 0;
  }
  PetscCall(SetUpLayout(v));
  {
    /* as a trial of the solver options (src/errors.c): a -scalar_ option that fails in the set-up (a monitor
       that needs what the solve lacks, a restart too large) is refused in one line */
    PetscErrorCode ierr;
    PetscCall(HbsphErrorsTrialBegin());
    ierr = ProbeScalarSolver(v);
    PetscCall(HbsphErrorsTrialEnd());
    PetscCall(ierr);
  }
  {
    KSP       ksp;
    PC        pc;
    PCType    type;
    PetscBool shell;
    PetscCall(SNESGetKSP(v->snes, &ksp));
    PetscCall(KSPGetPC(ksp, &pc));
    PetscCall(PCGetType(pc, &type));
    PetscCall(PetscObjectTypeCompare((PetscObject)pc, PCSHELL, &shell));
    /* the Picard operator is As (x) I_d (MAIJ; with free-slip walls a shell adding N): only the component
       preconditioner (or none) applies to it */
    PetscCheck(shell || sim->visc_preset == HBSPH_VISC_SOLVER_FIXEDPOINT, sim->comm, PETSC_ERR_USER_INPUT,
               "-pc_type %s cannot act on the viscous step's Picard operator As (x) I_d: choose the scalar preconditioner applied to each velocity component with -scalar_pc_type %s", type, type);
  }
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverDestroy(HbsphViscousSolver *vs)
{
  PetscFunctionBeginUser;
  if (!*vs) PetscFunctionReturn(0);
  if ((*vs)->sor_options) {
    /* the options database outlives the solver: a solver made after this one (the run's, after the
       start-up trial of src/preflight.c) starts with GAMG's own smoother and counts its own switch */
    PetscCall(PetscOptionsClearValue(NULL, "-scalar_mg_levels_ksp_type"));
    PetscCall(PetscOptionsClearValue(NULL, "-scalar_mg_levels_pc_type"));
  }
  PetscCall(SNESDestroy(&(*vs)->snes));
  PetscCall(KSPDestroy(&(*vs)->ksps));
  PetscCall(MatDestroy(&(*vs)->J));
  PetscCall(MatDestroy(&(*vs)->Jp));
  PetscCall(HbsphViscousJacobianDestroy(&(*vs)->jac));
  PetscCall(VecDestroy(&(*vs)->U));
  PetscCall(VecDestroy(&(*vs)->B));
  PetscCall(VecDestroy(&(*vs)->U0));
  PetscCall(VecDestroy(&(*vs)->xs));
  PetscCall(VecDestroy(&(*vs)->ys));
  PetscCall(PetscFree((*vs)->G));
  PetscCall(PetscFree4((*vs)->first.x, (*vs)->first.u, (*vs)->first.rho, (*vs)->first.vol));
  PetscCall(PetscFree4((*vs)->last.x, (*vs)->last.u, (*vs)->last.rho, (*vs)->last.vol));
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
  if (sim->lists_changed) PetscCall(SetUpLayout(vs));
  vs->loaded = PETSC_FALSE; /* P->u is u* now, not the content of any vector */
  if (sim->theta < 1.0) PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  PetscCall(VecGetArray(vs->B, &b));
  PetscCall(VecGetArray(vs->U, &u));
  {
    /* Initial guess: u* (no predictor), or the extrapolation u^n + (dt/dt_prev)(u^n - u^{n-1}), which is
       O(dt^2) from u^{n+1} on a smooth transient where u* is O(dt) away. */
    const PetscBool extrapolate = (PetscBool)(vs->predictor && sim->dt_prev > 0.0);
    const PetscReal ratio       = extrapolate ? sim->dt / sim->dt_prev : 0.0;
    PetscReal       c2 = 0.0;
    for (PetscInt i = 0; i < P->n_fluid * d; i++) {
      const PetscReal w = P->rho[i / d] / sim->eos.rho0; /* the residual's weight (FormFunction) */
      b[i]              = P->u[i] + (sim->theta < 1.0 ? (1.0 - sim->theta) * sim->dt * P->av[i] : 0.0);
      u[i]              = extrapolate ? P->uold[i] + ratio * P->du[i] : P->u[i];
      c2 += w * w * (u[i] - b[i]) * (u[i] - b[i]);
    }
    PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &c2, 1, MPIU_REAL, MPIU_SUM, sim->comm));
    vs->change_norm = PetscSqrtReal(c2);
  }
  PetscCall(VecRestoreArray(vs->U, &u));
  PetscCall(VecRestoreArray(vs->B, &b));
  PetscFunctionReturn(0);
}

/* Solve for u^{n+1} from u* (in P->u, its shear rate and viscosity current); the result goes to P->u. */
/* Near the Bingham limit the Picard operator's viscosity spans tau0/gd0 over the fluid's own (5e7 at
   gd0 = 1e-8): GAMG's default level smoother (Chebyshev on Jacobi, its spectrum estimated by a few Krylov
   steps) then makes an indefinite preconditioner and CG stops with DIVERGED_INDEFINITE_PC (measured: 11 rows,
   gd0 = 1e-8, step 36, picard: the true residual grows 10x in 3 CG iterations). Symmetric SOR on the levels
   is SPD whatever the contrast. Under GMRES (newton) the same preconditioner lets the preconditioned
   residual reach 1e-3 while the true one has not: Newton's direction is poor and the line search fails
   (gd0 = 1e-8, 11 rows: retries from step 69 on; with SOR smoothing none to steady state).
   After the first failed solve (of any reason) the scalar solver is rebuilt with
   -scalar_mg_levels_ksp_type richardson -scalar_mg_levels_pc_type sor for the rest of the run, unless the
   user chose a smoother or another scalar preconditioner. */
static PetscErrorCode SetSORSmootherOptions(HbsphViscousSolver vs)
{
  PetscFunctionBeginUser;
  PetscCall(PetscOptionsSetValue(NULL, "-scalar_mg_levels_ksp_type", "richardson"));
  PetscCall(PetscOptionsSetValue(NULL, "-scalar_mg_levels_pc_type", "sor"));
  /* hbsph's own options, not the user's: marked as used (a query marks them), so that a run whose scalar
     solve is built only after the command line is judged (a restart with another -visc_solver: the
     scalar KSP is made at its first set-up) is not refused for them (HbsphSimCheckOptionsUsed) */
  PetscCall(PetscOptionsHasName(NULL, NULL, "-scalar_mg_levels_ksp_type", NULL));
  PetscCall(PetscOptionsHasName(NULL, NULL, "-scalar_mg_levels_pc_type", NULL));
  vs->sor_options = PETSC_TRUE;
  PetscFunctionReturn(0);
}

static PetscErrorCode SwitchToSORSmoother(HbsphViscousSolver vs)
{
  PC        pcs;
  PetscBool gamg, user_ksp, user_pc;

  PetscFunctionBeginUser;
  if (vs->sor_smoother || !vs->ksps) PetscFunctionReturn(0);
  PetscCall(KSPGetPC(vs->ksps, &pcs));
  PetscCall(PetscObjectTypeCompare((PetscObject)pcs, PCGAMG, &gamg));
  PetscCall(PetscOptionsHasName(NULL, NULL, "-scalar_mg_levels_ksp_type", &user_ksp));
  PetscCall(PetscOptionsHasName(NULL, NULL, "-scalar_mg_levels_pc_type", &user_pc));
  if (!gamg || user_ksp || user_pc) PetscFunctionReturn(0);
  PetscCall(SetSORSmootherOptions(vs));
  PetscCall(PetscPrintf(vs->sim->comm, "step %" PetscInt_FMT ": viscous solve failed with the AMG's default smoother; SOR smoothing from now on (-scalar_mg_levels_pc_type sor)\n", vs->sim->step));
  PetscCall(KSPDestroy(&vs->ksps)); /* built anew, with the options, at the next set-up */
  vs->pc_valid     = PETSC_FALSE;
  vs->sor_smoother = PETSC_TRUE;
  vs->work.smoother_switches++;
  PetscFunctionReturn(0);
}

/* One SNES solve from the vector U as it is; counts its work. */
static PetscErrorCode SolveOnce(HbsphViscousSolver vs, PetscBool *converged)
{
  HbsphSim            sim = vs->sim;
  PetscInt            its, lits;
  SNESConvergedReason reason;

  PetscFunctionBeginUser;
  PetscCall(SNESSolve(vs->snes, NULL, vs->U));
  PetscCall(SNESGetConvergedReason(vs->snes, &reason));
  PetscCall(SNESGetIterationNumber(vs->snes, &its));
  PetscCall(SNESGetLinearSolveIterations(vs->snes, &lits));
  sim->snes_its += its;
  sim->ksp_its += lits;
  vs->work.ksp_its += lits;
  *converged = reason > 0 ? PETSC_TRUE : PETSC_FALSE;
  if (!*converged) PetscCall(SwitchToSORSmoother(vs));
  /* a kept preconditioner that let the linear solves grow long, or a failed solve, is built anew next time */
  if (!*converged || (its > 0 && (PetscReal)lits / its > vs->pc_rebuild_its)) vs->pc_weak = PETSC_TRUE;
  if (!*converged) PetscCall(PetscInfo(vs->snes, "Viscous SNES diverged: %s\n", SNESConvergedReasons[reason]));
  PetscFunctionReturn(0);
}

/* Continuation in the regularisation (-visc_continuation): after a failed solve, solve again from the
   initial guess through regularisations stronger by factor^k, k = K .. 0 (gd0 factor^k, Papanastasiou's
   m / factor^k), from the one of -visc_continuation_gamma0 down to the model's own, each stage starting
   from the solution of the one before. Near the Bingham limit the viscosity of the regularised model jumps
   by tau0/gd0 across gd0 and Newton's linear model fails a step off its point (the line search stalls with
   the residual far from zero); a step of the sequence changes the viscosity by at most the factor. */
/* The number of continuation stages after the first, K (none: -1): how much stronger than the model's the
   first stage's regularisation is, in factors of -visc_continuation_factor. */
static PetscErrorCode ContinuationStages(HbsphViscousSolver vs, PetscInt *K)
{
  HbsphSim        sim  = vs->sim;
  const PetscBool papa = (PetscBool)(sim->mu_fn == HbsphRheologyPapanastasiou), newtonian = (PetscBool)(sim->mu_fn == HbsphRheologyNewtonian);
  PetscReal       ratio = vs->cont_gamma0 / sim->rheo.gamma0; /* how much stronger the first stage is */

  PetscFunctionBeginUser;
  *K = -1;
  if (papa) ratio = PetscMax(ratio, vs->cont_gamma0 * sim->rheo.m); /* its yield term's scale is 1/m */
  if (newtonian || !vs->continuation || ratio <= 1.0) PetscFunctionReturn(0);
  *K = (PetscInt)PetscCeilReal(PetscLog10Real(ratio) / PetscLog10Real(vs->cont_factor) - 1e-12);
  PetscFunctionReturn(0);
}

static PetscErrorCode SolveWithContinuation(HbsphViscousSolver vs, PetscBool *converged)
{
  HbsphSim                  sim  = vs->sim;
  const HbsphRheologyParams save = sim->rheo;
  PetscInt                  K;

  PetscFunctionBeginUser;
  *converged = PETSC_FALSE;
  PetscCall(ContinuationStages(vs, &K));
  if (K < 0) PetscFunctionReturn(0);
  PetscCall(PetscInfo(vs->snes, "Viscous solve failed; continuation in the regularisation through %" PetscInt_FMT " stages\n", K + 1));
  PetscCall(VecCopy(vs->U0, vs->U));
  for (PetscInt k = K; k >= 0; k--) {
    const PetscReal s = PetscPowRealInt(vs->cont_factor, k);
    sim->rheo.gamma0  = save.gamma0 * s;
    sim->rheo.m       = save.m / s;
    vs->loaded        = PETSC_FALSE;
    PetscCall(SolveOnce(vs, converged));
    vs->work.continuation_stages++;
    if (!*converged) break;
  }
  sim->rheo  = save;
  vs->loaded = PETSC_FALSE;
  PetscFunctionReturn(0);
}

/* Picard fall-back (-visc_picard_fallback): after Newton and its continuation have failed, Picard
   iterations (the Picard matrix as the Jacobian, the l2 line search) from the initial guess. Newton can
   stall in a local minimum of ||F|| that is not a root: the viscous operator with particle viscosities is
   not the gradient of a convex dissipation, and at a yield event (a layer at the plug's edge yielding in
   one step) the root lies far from the old state. Picard's steps do not follow ||F|| downhill and get
   there (docs/RESULTS.md "Bingham cavity": 482 full-step iterations where Newton stalled; the l2 line
   search only scales each step to the least ||F|| along it). The same with any Newton Jacobian (exact,
   assembled or matrix-free). The SNES's Jacobian, line search and iteration limit are
   restored afterwards. */
static PetscErrorCode SolveWithPicardFallback(HbsphViscousSolver vs, PetscBool *converged)
{
  SNESLineSearch     ls;
  SNESLineSearchType lstype;
  char               lsname[64];
  PetscReal          atol, rtol, stol;
  PetscInt           maxit, maxf;
  Mat                A, Amat; /* Amat: the operator the SNES uses (the exact Jacobian, or -snes_mf_operator's) */

  PetscFunctionBeginUser;
  *converged = PETSC_FALSE;
  if (!vs->picard_fallback) PetscFunctionReturn(0);
  PetscCall(PetscInfo(vs->snes, "Viscous solve failed; Picard fall-back, at most %" PetscInt_FMT " iterations\n", vs->picard_fallback));
  PetscCall(HbsphViscousJacobianGetPicard(vs->jac, NULL, &A));
  PetscCall(SNESGetLineSearch(vs->snes, &ls));
  PetscCall(SNESLineSearchGetType(ls, &lstype));
  PetscCall(PetscStrncpy(lsname, lstype, sizeof(lsname))); /* the type's name goes with the old type */
  PetscCall(SNESGetTolerances(vs->snes, &atol, &rtol, &stol, &maxit, &maxf));
  PetscCall(SNESGetJacobian(vs->snes, &Amat, NULL, NULL, NULL));
  PetscCall(PetscObjectReference((PetscObject)Amat));
  PetscCall(SNESSetJacobian(vs->snes, vs->Jp, A, FormJacobian, vs));
  /* l2: Picard steps scaled to minimise ||F||^2 along them. With the pair shear rate (-operators accurate)
     full steps cycle at a yield event (the 12 x 12 Bingham cavity at gd0 = 1e-3: a period of 50 iterations
     between ||F|| = 0.36 and 0.50), where l2 converges in 123 (full steps damped by 0.5: 178); with the
     paper's operators both give the same run (ctest cavity_bingham_picard_fallback: 2 fall-backs) */
  PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHL2));
  PetscCall(SNESSetTolerances(vs->snes, atol, rtol, stol, vs->picard_fallback, maxf < 0 ? maxf : PetscMax(maxf, 10 * vs->picard_fallback)));
  PetscCall(VecCopy(vs->U0, vs->U));
  vs->loaded = PETSC_FALSE;
  PetscCall(SolveOnce(vs, converged));
  vs->work.picard_fallbacks++;
  PetscCall(SNESSetJacobian(vs->snes, Amat, A, FormJacobian, vs));
  PetscCall(MatDestroy(&Amat));
  PetscCall(SNESLineSearchSetType(ls, lsname));
  PetscCall(SNESLineSearchSetFromOptions(ls)); /* a new type starts from its defaults: the user's -snes_linesearch_ options again */
  PetscCall(SNESSetTolerances(vs->snes, atol, rtol, stol, maxit, maxf));
  PetscFunctionReturn(0);
}

/* Solve for u^{n+1} from u* (in P->u, its shear rate and viscosity current); the result goes to P->u. */
PetscErrorCode HbsphViscousSolverSolve(HbsphViscousSolver vs, PetscBool *converged)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_SOLVE, 0, 0, 0, 0));
  PetscCall(HbsphViscousSolverPrepare(vs));
  PetscCall(VecCopy(vs->U, vs->U0));
  sim->solves++;
  vs->work.solves++;
  {
    /* the stagnation test on the first solve only (see ConvergedStep), and only where a continuation or a
       Picard fall-back follows: elsewhere a stagnating solve that would have crept to convergence would
       cut dt instead (the jfnk preset at 11 rows, tau0 = 2.5 and gd0 = 1e-3: no continuation stage) */
    PetscInt K;
    PetscCall(ContinuationStages(vs, &K));
    vs->stag_on = (PetscBool)(vs->stag_its > 0 && (K >= 0 || vs->picard_fallback > 0));
  }
  PetscCall(SolveOnce(vs, converged));
  vs->stag_on = PETSC_FALSE;
  if (!*converged && vs->sor_smoother && vs->work.smoother_switches == 1 && !vs->sor_retried) {
    vs->sor_retried = PETSC_TRUE; /* the solve that failed, once more with the new smoother */
    PetscCall(VecCopy(vs->U0, vs->U));
    vs->loaded = PETSC_FALSE;
    PetscCall(SolveOnce(vs, converged));
  }
  if (!*converged) PetscCall(SolveWithContinuation(vs, converged));
  if (!*converged) PetscCall(SolveWithPicardFallback(vs, converged));
  if (*converged) {
    const PetscScalar *x;
    PetscCall(VecGetArrayRead(vs->U, &x));
    PetscCall(PetscArraycpy(P->u, x, P->n_fluid * P->dim));
    PetscCall(VecRestoreArrayRead(vs->U, &x));
  }
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_SOLVE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetObjects(HbsphViscousSolver vs, SNES *snes, Vec *U, Vec *B, Mat *A)
{
  PetscFunctionBeginUser;
  if (snes) *snes = vs->snes;
  if (U) *U = vs->U;
  if (B) *B = vs->B;
  if (A) PetscCall(HbsphViscousJacobianGetPicard(vs->jac, NULL, A));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetPicardOperator(HbsphViscousSolver vs, Mat *Jp)
{
  PetscFunctionBeginUser;
  *Jp = vs->Jp;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetJacobian(HbsphViscousSolver vs, HbsphViscousJacobian *jac, const PetscReal **G)
{
  PetscFunctionBeginUser;
  if (jac) *jac = vs->jac;
  if (G) *G = vs->G;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetJacobianType(HbsphViscousSolver vs, HbsphViscJacobianType *type)
{
  PetscFunctionBeginUser;
  *type = vs->jtype;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetPairRecord(HbsphViscousSolver vs, PetscBool *pair_record)
{
  PetscFunctionBeginUser;
  *pair_record = vs->pair_record;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetRtolChange(HbsphViscousSolver vs, PetscBool *rtol_change)
{
  PetscFunctionBeginUser;
  *rtol_change = vs->rtol_change;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetStagnation(HbsphViscousSolver vs, PetscInt *its, PetscReal *ratio)
{
  PetscFunctionBeginUser;
  if (its) *its = vs->stag_its;
  if (ratio) *ratio = vs->stag_ratio;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousSolverGetSNESType(HbsphViscousSolver vs, SNESType *type)
{
  PetscFunctionBeginUser;
  PetscCall(SNESGetType(vs->snes, type));
  PetscFunctionReturn(0);
}

/* The work of the viscous solves in this process: counts, and the time of each kind from the log events of
   the time-loop stage. */
PetscErrorCode HbsphViscousSolverGetWork(HbsphViscousSolver vs, HbsphViscousWork *work)
{
  PetscEventPerfInfo info;
  PetscLogEvent      ksp_solve;

  PetscFunctionBeginUser;
  *work = vs->work;
  PetscCall(PetscLogEventGetId("KSPSolve", &ksp_solve));
  PetscCall(PetscLogEventGetPerfInfo(HBSPH_STAGE_TIMELOOP, HBSPH_EVENT_VISC_RESIDUAL, &info));
  work->t_residual = info.time;
  PetscCall(PetscLogEventGetPerfInfo(HBSPH_STAGE_TIMELOOP, HBSPH_EVENT_VISC_MATRIX, &info));
  work->t_assembly = info.time;
  PetscCall(PetscLogEventGetPerfInfo(HBSPH_STAGE_TIMELOOP, HBSPH_EVENT_VISC_PCSETUP, &info));
  work->t_pc_setup = info.time;
  PetscCall(PetscLogEventGetPerfInfo(HBSPH_STAGE_TIMELOOP, ksp_solve, &info));
  work->t_ksp = info.time;
  PetscCall(PetscLogEventGetPerfInfo(HBSPH_STAGE_TIMELOOP, HBSPH_EVENT_VISC_SOLVE, &info));
  work->t_solve = info.time;
  PetscFunctionReturn(0);
}

/* The solver's state across steps, for a checkpoint (the arrays stay the solver's). Set-ups of a layout that
   the next solve replaces (the neighbour lists changed since) are not reported. */
PetscErrorCode HbsphViscousSolverGetState(HbsphViscousSolver vs, HbsphViscousSolverState *state)
{
  const PetscBool current = (PetscBool)(!vs->sim->lists_changed && vs->ksps && vs->pc_valid);

  PetscFunctionBeginUser;
  state->first        = vs->first;
  state->last         = vs->last;
  state->first.have   = (PetscBool)(current && vs->first.have && vs->first.n == vs->sim->P->n_owned);
  state->last.have    = (PetscBool)(state->first.have && vs->last.have);
  state->preset       = (PetscInt)vs->sim->visc_preset;
  state->jacobian     = (PetscInt)vs->jtype;
  state->pc_step      = vs->pc_step;
  state->pc_valid     = (PetscBool)(current && vs->pc_valid);
  state->pc_weak      = vs->pc_weak;
  state->sor_smoother = vs->sor_smoother;
  state->sor_retried  = vs->sor_retried;
  PetscFunctionReturn(0);
}

/* Owned positions x with what depends on them alone: the ghosts' positions, the kernel factors and the wall
   geometry. */
static PetscErrorCode PutPositions(HbsphSim sim, const PetscReal *x)
{
  HbsphParticles *P = sim->P;

  PetscFunctionBeginUser;
  PetscCall(PetscArraycpy(P->x, x, P->n_owned * P->dim));
  PetscCall(HbsphHaloUpdatePositions(sim->D, P));
  PetscCall(HbsphNeighboursUpdateKernel(sim->N, P, &sim->kernel));
  PetscCall(HbsphUpdateWallGeometry(sim));
  PetscFunctionReturn(0);
}

/* One set-up of the scalar preconditioner as the writing run made it: the particles put in the recorded
   state (positions with their halo, kernel and wall geometry, densities, volumes, velocities, the step and
   the regularisation), the Picard matrix assembled there and the scalar solve set up on it. */
static PetscErrorCode ReplaySetup(HbsphViscousSolver vs, const HbsphViscousSetup *rec)
{
  HbsphSim        sim = vs->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  n = P->n_owned, d = P->dim;
  Mat             As;

  PetscFunctionBeginUser;
  PetscCheck(rec->n == n, PETSC_COMM_SELF, PETSC_ERR_FILE_UNEXPECTED, "Restart: the viscous solver's state has %" PetscInt_FMT " particles on this rank, the layout %" PetscInt_FMT, rec->n, n);
  PetscCall(PutPositions(sim, rec->x));
  PetscCall(PetscArraycpy(P->rho, rec->rho, n));
  PetscCall(PetscArraycpy(P->vol, rec->vol, n));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->rho, 1));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->vol, 1));
  PetscCall(PetscArraycpy(P->u, rec->u, n * d));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->u, d));
  if (!HbsphOperatorsArePaper(sim)) PetscCall(HbsphUpdateOperatorGeometry(sim));
  sim->dt          = rec->dt;
  sim->rheo.gamma0 = rec->gamma0;
  sim->rheo.m      = rec->m;
  vs->recorded     = PETSC_FALSE; /* P holds the recorded state, not the last residual's */
  PetscCall(HbsphComputeShearRate(sim, P->u, vs->G));
  /* as FormJacobian assembled it then: the exact Jacobian's pass rounds As's values its own way */
  if (rec->exact) PetscCall(HbsphViscousJacobianAssembleExact(vs->jac, vs->G, PETSC_FALSE));
  else PetscCall(HbsphViscousJacobianAssemblePicard(vs->jac));
  vs->exact_assembly = rec->exact;
  PetscCall(HbsphViscousJacobianGetPicard(vs->jac, &As, NULL));
  PetscCall(KSPSetOperators(vs->ksps, As, As));
  PetscCall(KSPSetReusePreconditioner(vs->ksps, PETSC_FALSE));
  PetscCall(KSPSetUp(vs->ksps));
  PetscCall(KSPSetReusePreconditioner(vs->ksps, PETSC_TRUE));
  PetscFunctionReturn(0);
}

/* After a restart on as many ranks (the same layout, built from the same positions): the scalar
   preconditioner built again from the state of the writing run's set-ups (the hierarchy's, then the
   latest), its flags and the smoother switch, so that the run continues bitwise (ctest restart_*); the
   particles' fields are put back. On other ranks, or with another solver, only the smoother switch carries
   over. Collective. */
PetscErrorCode HbsphViscousSolverSetState(HbsphViscousSolver vs, const HbsphViscousSolverState *state)
{
  HbsphSim                  sim = vs->sim;
  HbsphParticles           *P   = sim->P;
  const PetscInt            d = P->dim, n = P->n_owned + P->n_ghost;
  const PetscReal           dt   = sim->dt;
  const HbsphRheologyParams rheo = sim->rheo;
  PetscReal                *sx, *su, *srho, *svol, *smu, *sgd;

  PetscFunctionBeginUser;
  if (state->sor_smoother && !vs->sor_smoother) {
    /* as SwitchToSORSmoother: only for the scalar AMG, and not over the user's choice of smoother */
    char      type[64] = PCGAMG;
    PetscBool gamg, user_ksp, user_pc;
    PetscCall(PetscOptionsGetString(NULL, NULL, "-scalar_pc_type", type, sizeof type, NULL));
    PetscCall(PetscStrcmp(type, PCGAMG, &gamg));
    PetscCall(PetscOptionsHasName(NULL, NULL, "-scalar_mg_levels_ksp_type", &user_ksp));
    PetscCall(PetscOptionsHasName(NULL, NULL, "-scalar_mg_levels_pc_type", &user_pc));
    /* the scalar KSP does not exist yet here: it is made at the first set-up, with these options */
    if (gamg && sim->visc_preset != HBSPH_VISC_SOLVER_JACOBI && !user_ksp && !user_pc) PetscCall(SetSORSmootherOptions(vs));
    vs->sor_smoother = PETSC_TRUE;
  }
  vs->sor_retried = state->sor_retried;
  /* set-ups of another solver (the run restarted with other -visc_solver / -visc_jacobian) are not this
     one's: it builds its own */
  if (!state->first.have || sim->visc_preset == HBSPH_VISC_SOLVER_FIXEDPOINT || state->preset != (PetscInt)sim->visc_preset || state->jacobian != (PetscInt)vs->jtype) PetscFunctionReturn(0);
  if (sim->lists_changed) PetscCall(SetUpLayout(vs));
  PetscCall(PetscMalloc6(P->n_owned * d + 1, &sx, n * d + 1, &su, n + 1, &srho, n + 1, &svol, n + 1, &smu, n + 1, &sgd));
  PetscCall(PetscArraycpy(sx, P->x, P->n_owned * d));
  PetscCall(PetscArraycpy(su, P->u, n * d));
  PetscCall(PetscArraycpy(srho, P->rho, n));
  PetscCall(PetscArraycpy(svol, P->vol, n));
  PetscCall(PetscArraycpy(smu, P->mu, n));
  PetscCall(PetscArraycpy(sgd, P->gd, n));

  PetscCall(CreateScalarKSP(vs));
  PetscCall(ReplaySetup(vs, &state->first));
  PetscCall(RecordSetup(vs, &vs->first));
  if (state->last.have) {
    PetscCall(ReplaySetup(vs, &state->last));
    PetscCall(RecordSetup(vs, &vs->last));
  }
  vs->pc_step  = state->pc_step;
  vs->pc_valid = state->pc_valid;
  vs->pc_weak  = state->pc_weak;
  vs->loaded   = PETSC_FALSE;

  sim->dt   = dt;
  sim->rheo = rheo;
  PetscCall(PutPositions(sim, sx));
  PetscCall(PetscArraycpy(P->u, su, n * d));
  PetscCall(PetscArraycpy(P->rho, srho, n));
  PetscCall(PetscArraycpy(P->vol, svol, n));
  PetscCall(PetscArraycpy(P->mu, smu, n));
  PetscCall(PetscArraycpy(P->gd, sgd, n));
  if (!HbsphOperatorsArePaper(sim)) PetscCall(HbsphUpdateOperatorGeometry(sim));
  PetscCall(PetscFree6(sx, su, srho, svol, smu, sgd));
  PetscFunctionReturn(0);
}
