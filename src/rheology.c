/* Rheology registry and the per-particle velocity gradient, shear rate and effective viscosity.
   (grad u)_i = [sum_j V_j (u_j - u_i) (x) grad_i W_ij] R_i over all neighbours (PHYSICS.md "Rheology";
   R_i = I, or the renormalisation and quadratic-wall matrix of operators.h, -shear_gradient and
   -wall_velocity), with the wall velocities of -wall_velocity (HbsphWallFactor); gd_i = sqrt(2 D:D);
   mu_i = mu_eff(gd_i) (-shear_gradient deconvolved: of the gradient 2 G_i - <G>_i). Wall particles get the Shepard average of the fluid viscosity next to them
   (-wall_viscosity shepard), PHYSICS.md "Walls". -shear_rate pair takes the pair viscosities from these
   gradients (viscous.c), so they are kept, and refreshed on the ghosts. */
#include <hbsph/viscous_terms.h>

PetscFunctionList HbsphRheologyList = NULL;

/* The registered models (include/hbsph/rheology.h): adding one is its function there and one line here. */
#define HBSPH_RHEOLOGY_LIST(X) \
  X("herschel_bulkley", HbsphRheologyHerschelBulkley) \
  X("bingham", HbsphRheologyBingham) \
  X("power_law", HbsphRheologyPowerLaw) \
  X("newtonian", HbsphRheologyNewtonian) \
  X("papanastasiou", HbsphRheologyPapanastasiou) \
  X("bercovier_engelman", HbsphRheologyBercovierEngelman)

/* the laws' external definitions (their inline definitions are in rheology.h), so each has one address */
#define HBSPH_RHEOLOGY_EXTERN(name, fn) extern inline void fn(const HbsphRheologyParams *, PetscReal, PetscReal *, PetscReal *);
HBSPH_RHEOLOGY_LIST(HBSPH_RHEOLOGY_EXTERN)
extern inline PetscReal HbsphFlowPower(PetscReal, PetscReal);

/* their names, "herschel_bulkley, bingham, ...", for messages (the list's ", " before the first skipped) */
#define HBSPH_RHEOLOGY_NAME(name, fn) ", " name
const char *const HbsphRheologyNames = HBSPH_RHEOLOGY_LIST(HBSPH_RHEOLOGY_NAME) + 2;

PetscErrorCode HbsphRheologyRegisterAll(void)
{
  PetscFunctionBeginUser;
  if (HbsphRheologyList) PetscFunctionReturn(0);
#define HBSPH_RHEOLOGY_REGISTER(name, fn) PetscCall(PetscFunctionListAdd(&HbsphRheologyList, name, fn));
  HBSPH_RHEOLOGY_LIST(HBSPH_RHEOLOGY_REGISTER)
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
   -beta (u_i - U_j); with slip (sim->slip_walls, one branch per pair) a free-slip wall's normal difference
   instead (HbsphSlipWallDifference). */
HBSPH_INLINE void ShearRateLoop(const PetscInt d, const PetscBool morris, const PetscBool slip, HbsphSim sim, const PetscReal *u_, PetscReal *Gout)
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
      if (slip && kind[j] == (PetscReal)HBSPH_KIND_SLIP_WALL) { /* its normal difference alone */
        PetscReal du[HBSPH_MAX_DIM];
        HbsphSlipWallDifference(d, &P->wnormal[j * d], ui, &u[j * d], du);
        for (PetscInt a = 0; a < d; a++)
          for (PetscInt b = 0; b < d; b++) G[a * d + b] += du[a] * Vj * Fq * rij[b];
        continue;
      }
      const PetscReal wj = (fluid || !morris) ? 1.0 : HbsphWallBeta(sim, i, j);
      for (PetscInt a = 0; a < d; a++) {
        const PetscReal dua = -wj * (ui[a] - u[j * d + a]) * Vj * Fq;
        for (PetscInt b = 0; b < d; b++) G[a * d + b] += dua * rij[b];
      }
    }
    P->gd[i] = HbsphShearRate(sim->shear_norm, d, G);
    sim->mu_fn(&sim->rheo, P->gd[i], &P->mu[i], &dmu);
    if (Gout)
      for (PetscInt k = 0; k < d * d; k++) Gout[i * d * d + k] = G[k];
  }
}

/* The operator options (any but the paper's): the velocity gradient G_i = S_i R_i of operators.h (kept in
   P->G), and the shear rate and viscosity of the owned fluid particles. */
HBSPH_INLINE void OptionsShearRateLoop(const PetscInt d, HbsphSim sim, const PetscReal *u_, PetscReal *Gdst, PetscReal *Gout, PetscBool viscosity)
{
  HbsphParticles *P = sim->P;
  /* the arrays and the row's own data in restrict locals (the stores to Gdst and Gout come after the row's
     pairs), the pairs within the support ([offset, act): F != 0) */
  const PetscReal *restrict x = P->x, *restrict u = u_, *restrict vol = P->vol, *restrict kind = P->kind, *restrict Fq = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  const PetscBool need_R = sim->need_R;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal S[9] = {0}, G[9], xi[HBSPH_MAX_DIM], ui[HBSPH_MAX_DIM];
    for (PetscInt a = 0; a < d; a++) {
      xi[a] = x[i * d + a];
      ui[a] = u[i * d + a];
    }
    for (PetscInt q = offset[i]; q < act[i]; q++) {
      const PetscInt j = idx[q];
      PetscReal      rij[HBSPH_MAX_DIM], du[HBSPH_MAX_DIM];
      (void)HbsphPairSeparation(d, xi, &x[j * d], rij); /* F(r) is cached per pair */
      if (kind[j] == (PetscReal)HBSPH_KIND_FLUID) /* HbsphIsFluid */
        for (PetscInt a = 0; a < d; a++) du[a] = u[j * d + a] - ui[a];
      else if (kind[j] == (PetscReal)HBSPH_KIND_SLIP_WALL) HbsphSlipWallDifference(d, &P->wnormal[j * d], ui, &u[j * d], du);
      else HbsphWallDifference(d, HbsphWallFactor(sim, i, j), ui, &u[j * d], NULL, NULL, du); /* quadratic: G_i v is in R_i */
      HbsphGradientAdd(d, vol[j], Fq[q], rij, du, S);
    }
    HbsphGradientApply(d, S, need_R ? &P->R[i * d * d] : NULL, G);
    for (PetscInt k = 0; k < d * d; k++) Gdst[i * d * d + k] = G[k];
    if (Gout)
      for (PetscInt k = 0; k < d * d; k++) Gout[i * d * d + k] = G[k];
    if (viscosity) {
      PetscReal dmu;
      P->gd[i] = HbsphShearRate(sim->shear_norm, d, G);
      sim->mu_fn(&sim->rheo, P->gd[i], &P->mu[i], &dmu);
    }
  }
}

/* OptionsShearRateLoop instantiated out of line: inlined into HbsphComputeShearRate beside the paper's loop
   it made that loop's code 10% longer in 3D (callgrind, -operators paper -dim 3) */
static HBSPH_NOINLINE void OptionsShearRate(HbsphSim sim, const PetscReal *u, PetscReal *Gdst, PetscReal *Gout, PetscBool viscosity)
{
  HBSPH_DIM_DISPATCH(sim->P->dim, OptionsShearRateLoop, sim, u, Gdst, Gout, viscosity);
}

/* -shear_gradient deconvolved: Gs_i = 2 G_i - <G>_i over the fluid (operators.h), its shear rate and viscosity. */
HBSPH_INLINE void DeconvolveLoop(const PetscInt d, HbsphSim sim)
{
  HbsphParticles *P = sim->P;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal *b = &P->mls[i * (HBSPH_MAX_DIM + 1)], w0 = P->vol[i] * HbsphKernelW(&sim->kernel, 0.0);
    PetscReal        avg[9], dmu;
    for (PetscInt k = 0; k < d * d; k++) avg[k] = w0 * P->G[i * d * d + k];
    for (PetscInt q = sim->N->offset[i]; q < sim->N->act[i]; q++) { /* the pairs within the support */
      const PetscInt j = sim->N->idx[q];
      if (sim->N->F[q] == 0.0 || !HbsphIsFluid(P, j)) continue;
      PetscReal       rji[HBSPH_MAX_DIM];
      const PetscReal r2 = HbsphPairSeparation(d, &P->x[j * d], &P->x[i * d], rji);
      const PetscReal w  = HbsphInterpolationWeight(d, P->vol[j], HbsphKernelW(&sim->kernel, PetscSqrtReal(r2)), b, rji);
      for (PetscInt k = 0; k < d * d; k++) avg[k] += w * P->G[j * d * d + k];
    }
    for (PetscInt k = 0; k < d * d; k++) P->Gs[i * d * d + k] = 2.0 * P->G[i * d * d + k] - b[HBSPH_MAX_DIM] * avg[k];
    P->gd[i] = HbsphShearRate(sim->shear_norm, d, &P->Gs[i * d * d]);
    sim->mu_fn(&sim->rheo, P->gd[i], &P->mu[i], &dmu);
  }
}

/* The velocity gradients G (d x d per local particle) of the operator options (not the paper's) of the
   velocity field u (owned + ghosts, halo current): G_i = S_i R_i for the owned fluid, zero for the owned
   walls, then the halo. Linear in u: of a direction whose walls' entries are zero, it is the change of the
   gradients along it (the exact Jacobian's product, viscous_jacobian.c). */
PetscErrorCode HbsphComputeVelocityGradient(HbsphSim sim, const PetscReal *u, PetscReal *G)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;

  PetscFunctionBeginUser;
  PetscCheck(!HbsphOperatorsArePaper(sim), sim->comm, PETSC_ERR_ARG_WRONGSTATE, "HbsphComputeVelocityGradient serves the operator options");
  OptionsShearRate(sim, u, G, NULL, PETSC_FALSE);
  PetscCall(PetscArrayzero(&G[P->n_fluid * d * d], (P->n_owned - P->n_fluid) * d * d));
  PetscCall(HbsphHaloUpdate(sim->D, P, G, d * d));
  PetscFunctionReturn(0);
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
  if (sim->shear_gradient == HBSPH_GRADIENT_DECONVOLVED) {
    OptionsShearRate(sim, u, P->G, Gout, PETSC_FALSE);
    PetscCall(HbsphHaloUpdate(sim->D, P, P->G, d * d)); /* <G> reads the neighbours' gradients */
    HBSPH_DIM_DISPATCH(d, DeconvolveLoop, sim);
    if (sim->shear_rate == HBSPH_SHEAR_RATE_PAIR) PetscCall(HbsphHaloUpdate(sim->D, P, P->Gs, d * d));
  } else if (!HbsphOperatorsArePaper(sim)) {
    OptionsShearRate(sim, u, P->G, Gout, PETSC_TRUE);
    if (sim->shear_rate == HBSPH_SHEAR_RATE_PAIR) PetscCall(HbsphHaloUpdate(sim->D, P, P->G, d * d));
  } else if (sim->slip_walls) {
    if (sim->wall_vel == HBSPH_WALL_VEL_MORRIS) HBSPH_DIM_DISPATCH(d, ShearRateLoop, PETSC_TRUE, PETSC_TRUE, sim, u, Gout);
    else HBSPH_DIM_DISPATCH(d, ShearRateLoop, PETSC_FALSE, PETSC_TRUE, sim, u, Gout);
  } else if (sim->wall_vel == HBSPH_WALL_VEL_MORRIS) HBSPH_DIM_DISPATCH(d, ShearRateLoop, PETSC_TRUE, PETSC_FALSE, sim, u, Gout);
  else HBSPH_DIM_DISPATCH(d, ShearRateLoop, PETSC_FALSE, PETSC_FALSE, sim, u, Gout);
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
