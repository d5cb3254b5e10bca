/* One pair of the viscous operator as the residual (viscous.c) and the Picard matrix (viscous_solver.c)
   both use it, so that they agree to round-off (ctest mpi_terms*): a_v,i = sum_j c_ij du_ij [- mu_i G_i s1_i],
   c_ij = K_ij w_ij mu_ij, with the options' pair weight w_ij (morris 1, normalised 2/(n_i + n_j), consistent
   A_i : e e), pair viscosity mu_ij (the mean of the particles' or -shear_rate pair's midpoint value) and wall
   difference (operators.h). */
#pragma once
#include <hbsph/hbsph.h>
#include <hbsph/shear.h>

/* Is the Picard matrix symmetric (for equal masses)? Not when the residual depends on G_i (quadratic
   walls, the consistent operator). */
static inline PetscBool HbsphViscousOperatorSymmetric(HbsphSim sim)
{
  return (PetscBool)(sim->wall_vel != HBSPH_WALL_VEL_QUADRATIC && sim->visc_op != HBSPH_VISC_OP_CONSISTENT);
}

/* The paper's operators (with the Morris walls)? They keep the specialised pair loops of rheology.c and
   viscous.c; any other set takes the loops of the operator options. */
static inline PetscBool HbsphOperatorsArePaper(HbsphSim sim)
{
  return (PetscBool)(sim->shear_gradient == HBSPH_GRADIENT_SPH && sim->shear_rate == HBSPH_SHEAR_RATE_PARTICLE && sim->visc_op == HBSPH_VISC_OP_MORRIS && sim->wall_vel != HBSPH_WALL_VEL_QUADRATIC);
}

/* Does the exact Jacobian (-visc_jacobian exact) linearise these operators? The paper's (its factored pair
   coefficients), and the operator options with the pair shear rate on the corrected or SPH gradient (the
   pair viscosity's derivative along the pair's midpoint gradient); not -shear_gradient deconvolved or
   -shear_rate particle with the options, whose Newton step stays matrix-free (-visc_jacobian mf). */
static inline PetscBool HbsphOperatorsHaveExactJacobian(HbsphSim sim)
{
  return (PetscBool)(HbsphOperatorsArePaper(sim) || (sim->shear_rate == HBSPH_SHEAR_RATE_PAIR && sim->shear_gradient != HBSPH_GRADIENT_DECONVOLVED));
}

typedef struct {
  PetscReal c;                 /* the pair's part of a_v,i is c du: K_ij w_ij mu_ij (walls at rest or Morris: times f) */
  PetscReal f;                 /* walls: u_j - u_i = -f (u_i - U_w) [+ G_i v] */
  PetscReal fdiag;             /* the scalar matrix's coefficient of u_i in c du is -c fdiag: 1, beta^2 for quadratic
                                  walls, 0 for a free-slip wall (its normal -c n n^T is not scalar: HbsphViscousJacobian) */
  PetscReal v[HBSPH_MAX_DIM];  /* quadratic walls: v_ij */
  PetscReal du[HBSPH_MAX_DIM]; /* u_j - u_i (walls at rest or Morris: U_w - u_i, f being in c) */
  PetscReal gd, mu;            /* the pair's shear rate (-shear_rate pair; else -1) and viscosity mu_ij */
  PetscReal dmu;               /* d mu_ij / d gd (-shear_rate pair; else 0) */
  PetscReal kw;                /* K_ij w_ij: c = kw mu_ij (walls at rest or Morris: times f) */
  PetscReal w, r2;             /* the pair weight w_ij of -visc_operator and |r_ij|^2 */
  PetscBool fluid, quadratic, slip; /* slip: a free-slip wall, du = -(n . (u_i - U_w)) n (HbsphSlipWallDifference) */
} HbsphViscousPairTerm;

/* The scalar Picard matrix's coefficient of u_i in the pair term c du, as a multiple of -c: 1 (fluid
   neighbours and walls at rest or Morris, whose f is in c), f = beta^2 for a quadratic wall, 0 for a
   free-slip wall (its -c n n^T is not scalar). */
static inline PetscReal HbsphViscousPairFdiag(const HbsphViscousPairTerm *t)
{
  return t->slip ? 0.0 : (t->quadratic ? t->f : 1.0);
}

/* The pair's kinematics: t->fluid, slip, quadratic, f, v and du (u_j - u_i; a wall's -f (u_i - U_w) [+ G_i v]) at
   the velocities u (owned + ghosts) with the gradients G (for the quadratic wall's G_i v) and, if Gq is
   given (-shear_rate pair), the pair's midpoint gradient from the gradients Gs. For fixed positions they are
   linear in (u, G, Gs): given a direction x (the walls' entries zero) and its gradients, they are the
   changes of du and Gq along x that the exact Jacobian's product needs (viscous_jacobian.c). */
HBSPH_INLINE void HbsphViscousPairKinematics(const PetscInt d, HbsphSim sim, PetscInt i, PetscInt j, const PetscReal *rij, PetscReal r2, const PetscReal *u, const PetscReal *G, const PetscReal *Gs, HbsphViscousPairTerm *t, PetscReal *Gq)
{
  const HbsphParticles *P = sim->P;
  PetscReal             rji[HBSPH_MAX_DIM], n[HBSPH_MAX_DIM], beta = 1.0, d_i = 0.0;

  /* a free-slip wall: a wall at rest (its own velocity, beta = 0) whatever -wall_velocity, with the normal
     difference only */
  const PetscBool         slip = HbsphIsSlipWall(P, j);
  const HbsphWallVelocity wk   = slip ? HBSPH_WALL_VEL_ZERO : sim->wall_vel;

  for (PetscInt a = 0; a < d; a++) rji[a] = -rij[a];
  t->fluid     = HbsphIsFluid(P, j);
  t->slip      = slip;
  t->quadratic = (PetscBool)(!t->fluid && wk == HBSPH_WALL_VEL_QUADRATIC);
  t->f         = 0.0;
  if (t->fluid)
    for (PetscInt a = 0; a < d; a++) t->du[a] = u[j * d + a] - u[i * d + a];
  else if (slip) {
    beta = 0.0;
    HbsphSlipWallDifference(d, &P->wnormal[j * d], &u[i * d], &u[j * d], t->du);
  } else {
    beta = HbsphWallBeta(sim, i, j);
    t->f = HbsphWallDiffFactor(wk, beta);
    if (wk != HBSPH_WALL_VEL_ZERO) d_i = HbsphWallPairGeometry(sim, i, j, n);
    if (t->quadratic) HbsphQuadraticWallVector(d, beta, P->wdist[j], n, rji, t->v);
    HbsphWallDifference(d, t->f, &u[i * d], &u[j * d], &G[i * d * d], t->quadratic ? t->v : NULL, t->du);
  }
  if (Gq) {
    if (t->fluid) HbsphPairGradient(d, &Gs[i * d * d], &Gs[j * d * d], t->du, rji, r2, Gq);
    else HbsphWallPairGradient(d, wk, beta, d_i, P->wdist[j], n, &Gs[i * d * d], &u[i * d], &u[j * d], t->du, rji, r2, Gq);
  }
}

/* The pair (i, j = N->idx[q]) at the velocities u (owned + ghosts; G_i, and G_j for -shear_rate pair,
   current), with the rheology law (sim->mu_fn; the pair loops pass it as a constant, HBSPH_RHEOLOGY_DISPATCH,
   so that it is inlined and what they do not read of it, d mu / d gd, is not computed). d: the dimension
   (a constant after the dispatch). For a fluid pair everything but K_ij is symmetric in (i, j), bitwise:
   the explicit step's OptionsHalfLoop (viscous.c) evaluates such a pair once for both rows. */
HBSPH_INLINE void HbsphViscousPairLaw(const PetscInt d, HbsphSim sim, PetscInt i, PetscInt q, const PetscReal *u, HbsphRheologyFn law, HbsphViscousPairTerm *t)
{
  const HbsphParticles *P = sim->P;
  const PetscInt        j = sim->N->idx[q];
  PetscReal             rij[HBSPH_MAX_DIM], mu, dmu = 0.0, w = 1.0, Gq[HBSPH_MAX_DIM * HBSPH_MAX_DIM];
  const PetscReal       r2 = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
  const PetscReal       K  = HbsphViscousK(P->mass[j], P->rho[i], P->rho[j], sim->N->F[q], r2, sim->eta2);
  const PetscReal      *Gs = sim->shear_gradient == HBSPH_GRADIENT_DECONVOLVED ? P->Gs : P->G; /* for the pair shear rate */

  const PetscBool       pair = (PetscBool)(sim->shear_rate == HBSPH_SHEAR_RATE_PAIR);

  HbsphViscousPairKinematics(d, sim, i, j, rij, r2, u, P->G, Gs, t, pair ? Gq : NULL);
  if (pair) {
    t->gd = HbsphShearRate(sim->shear_norm, d, Gq);
    HbsphRheologyCall(law, &sim->rheo, t->gd, &mu, &dmu);
  } else {
    t->gd = -1.0;
    mu    = HbsphPairViscosity(sim, i, j);
  }
  t->mu  = mu;
  t->dmu = dmu;
  if (sim->visc_op == HBSPH_VISC_OP_NORMALISED) w = HbsphNormalisedWeight(P->nlap[i], t->fluid ? P->nlap[j] : -1.0);
  else if (sim->visc_op == HBSPH_VISC_OP_CONSISTENT) w = HbsphConsistentWeight(d, &P->acons[i * HBSPH_SYM_MAX], rij, r2);
  t->w     = w;
  t->r2    = r2;
  t->kw    = K * w;
  t->c     = t->kw * mu;
  t->fdiag = HbsphViscousPairFdiag(t);
  if (!t->fluid && !t->quadratic && !t->slip) {
    /* c (-f (u_i - U_w)) as (c f) (U_w - u_i): the rounding of the paper's operators' pair loop (viscous.c ViscousLoop) */
    t->c *= t->f;
    for (PetscInt a = 0; a < d; a++) t->du[a] = -(u[i * d + a] - u[j * d + a]);
  }
}

/* The pair with the run's rheology law (the matrices, the tests). */
HBSPH_INLINE void HbsphViscousPair(const PetscInt d, HbsphSim sim, PetscInt i, PetscInt q, const PetscReal *u, HbsphViscousPairTerm *t)
{
  HbsphViscousPairLaw(d, sim, i, q, u, sim->mu_fn, t);
}
